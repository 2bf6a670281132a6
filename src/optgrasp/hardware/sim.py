"""A simulated chain of Dynamixel MX servos on a pseudo-terminal, answering Protocol 1.0.

Any Dynamixel client can open :attr:`SimulatedChain.port` like a serial
device. The chain runs in a background thread (use it as a context manager),
keeps a log of every goal position written, and injects faults on request.
By default it holds the servos of Justina's servo map.
"""

from __future__ import annotations

import enum
import logging
import os
import select
import threading
import time
import tty
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Self

from optgrasp.errors import InvalidInput
from optgrasp.hardware import protocol as p
from optgrasp.hardware.servo_map import ServoMap, load_servo_map
from optgrasp.hardware.servos import (
    DRIVE_MODE_REVERSE,
    DRIVE_MODE_SLAVE,
    RAD_PER_TICK,
    get_model,
    ticks_to_rad,
)
from optgrasp.hardware.sim_servo import (
    ERR_INSTRUCTION,
    ERR_OVERHEATING,
    ERR_OVERLOAD,
    ERR_RANGE,
    SimServo,
)

log = logging.getLogger(__name__)

_TICK_S = 0.002  # physics step while idle


class Fault(enum.Enum):
    """Faults a servo can be told to produce."""

    DROP = "drop"                  # the next replies are not sent
    BAD_CHECKSUM = "bad_checksum"  # the next replies carry a wrong checksum
    LATE = "late"                  # the next replies come ``late_s`` late
    OVERLOAD = "overload"          # persistent overload bit (torque shuts down)
    OVERHEATING = "overheating"    # persistent overheating bit (torque shuts down)
    FREEZE = "freeze"              # the next packets are neither applied nor answered
    IGNORE_GOALS = "ignore_goals"  # the next goal positions of sync writes are dropped silently
    STALL = "stall"                # persistent: the shaft is blocked, no error bit is set


#: faults that persist until :meth:`SimulatedChain.clear_faults` (``count`` is ignored)
PERSISTENT_FAULTS = (Fault.OVERLOAD, Fault.OVERHEATING, Fault.STALL)


@dataclass(frozen=True)
class GoalRecord:
    """A goal position written to a servo (``accepted`` False if the servo refused it)."""

    time_s: float
    servo_id: int
    ticks: int
    accepted: bool


@dataclass(frozen=True)
class ServoSpec:
    """A servo of the chain: ``master_id`` set for a slave."""

    id: int
    model: str
    position: int = 2048
    drive_mode: int = 0
    master_id: int | None = None


def specs_from_map(smap: ServoMap) -> list[ServoSpec]:
    """The servos of a servo map, at their zero positions, slaves in slave drive mode."""
    specs: list[ServoSpec] = []
    for j in smap.joints:
        specs.append(ServoSpec(j.id, j.model, j.zero_ticks))
        if j.slave:
            mode = DRIVE_MODE_SLAVE | (DRIVE_MODE_REVERSE if j.slave.reverse else 0)
            pos = 4096 - j.zero_ticks if j.slave.reverse else j.zero_ticks
            specs.append(ServoSpec(j.slave.id, j.slave.model, pos, mode, j.id))
    if smap.gripper:
        specs += [ServoSpec(f.id, f.model, f.zero_ticks) for f in smap.gripper.servos]
    return specs


class SimulatedChain:
    """Servos on a pty. ``wire_time`` delays every reply by its transmission time at
    ``baudrate`` (10 bits per byte) plus the servo's return delay."""

    def __init__(
        self,
        servos: Sequence[ServoSpec] | ServoMap | None = None,
        *,
        baudrate: int | None = None,
        wire_time: bool = False,
        late_s: float = 0.05,
    ) -> None:
        smap = load_servo_map() if servos is None else servos
        if isinstance(smap, ServoMap):
            baudrate = baudrate or smap.baudrate
            specs = specs_from_map(smap)
        else:
            specs = list(smap)
        if not specs:
            raise InvalidInput("a simulated chain needs at least one servo")
        self.baudrate = baudrate or 1_000_000
        if self.baudrate <= 0:
            raise InvalidInput(f"baudrate must be positive, got {self.baudrate}")
        self.wire_time = wire_time
        self.late_s = late_s
        self.servos: list[SimServo] = []
        self._masters: dict[int, int] = {}
        baud_reg = max(0, min(254, round(2_000_000 / self.baudrate) - 1))
        for spec in specs:
            servo = SimServo(get_model(spec.model), spec.id, spec.position)
            servo.mem[4] = baud_reg
            if spec.drive_mode:
                servo.set("drive_mode", spec.drive_mode)
            if spec.master_id is not None:
                self._masters[spec.id] = spec.master_id
            self.servos.append(servo)
        ids = [s.id for s in self.servos]
        if len(set(ids)) != len(ids):
            raise InvalidInput(f"duplicate servo IDs in the simulated chain: {ids}")
        self._lock = threading.RLock()
        self._faults: dict[tuple[int, Fault], int] = {}
        self._goals: list[GoalRecord] = []
        self._outbox: list[tuple[float, bytes]] = []
        self._bus_free = 0.0
        self._t0 = time.monotonic()
        self._last_step = self._t0
        self._thread: threading.Thread | None = None
        self._fds: list[int] = []
        self.port = ""
        self.instructions_seen = 0

    # --- lifecycle ---------------------------------------------------------------
    def start(self) -> SimulatedChain:
        """Open the pty and start answering in a background thread."""
        if self._thread is not None:
            return self
        master, slave = os.openpty()
        tty.setraw(slave)
        os.set_blocking(master, False)
        wake_r, wake_w = os.pipe()
        self._fds = [master, slave, wake_r, wake_w]
        self._master, self._wake_r, self._wake_w = master, wake_r, wake_w
        self.port = os.ttyname(slave)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="dynamixel-sim", daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        """Stop the thread and close every file descriptor."""
        if self._thread is None:
            return
        self._stop.set()
        os.write(self._wake_w, b"x")
        self._thread.join(timeout=5.0)
        self._thread = None
        for fd in self._fds:
            os.close(fd)
        self._fds = []

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- inspection and faults -----------------------------------------------------
    def servo(self, servo_id: int) -> SimServo:
        """The simulated servo answering at ``servo_id`` (read its state under :attr:`lock`)."""
        for s in self.servos:
            if s.id == servo_id:
                return s
        raise InvalidInput(f"no simulated servo with ID {servo_id}")

    @property
    def lock(self) -> threading.RLock:
        return self._lock

    @property
    def goal_log(self) -> tuple[GoalRecord, ...]:
        """Every goal position written so far, in order."""
        with self._lock:
            return tuple(self._goals)

    def inject(self, servo_id: int, fault: Fault | str, count: int = 1) -> None:
        """Make ``servo_id`` produce ``fault`` on its next ``count`` replies (``freeze``: the
        next ``count`` packets addressed to it; ``ignore_goals``: its next ``count`` goals
        of sync writes); overload, overheating and stall persist until :meth:`clear_faults`."""
        try:
            fault = Fault(fault)
        except ValueError:
            known = [f.value for f in Fault]
            raise InvalidInput(f"unknown fault {fault!r}; known: {known}") from None
        if count < 1:
            raise InvalidInput(f"fault count must be at least 1, got {count}")
        with self._lock:
            servo = self.servo(servo_id)
            if fault is Fault.OVERLOAD:
                servo.sticky_errors |= ERR_OVERLOAD
            elif fault is Fault.OVERHEATING:
                servo.sticky_errors |= ERR_OVERHEATING
            elif fault is Fault.STALL:
                servo.stalled = True
            else:
                self._faults[(servo_id, fault)] = self._faults.get((servo_id, fault), 0) + count

    def clear_faults(self, servo_id: int | None = None) -> None:
        """Remove pending and persistent faults (of one servo, or all)."""
        with self._lock:
            for s in self.servos:
                if servo_id is None or s.id == servo_id:
                    s.sticky_errors = 0
                    s.stalled = False
            self._faults = {k: v for k, v in self._faults.items()
                            if servo_id is not None and k[0] != servo_id}

    # --- the thread ------------------------------------------------------------------
    def _run(self) -> None:
        decoder = p.PacketDecoder()
        while not self._stop.is_set():
            with self._lock:
                timeout = _TICK_S
                if self._outbox:
                    timeout = max(0.0, min(timeout, self._outbox[0][0] - time.monotonic()))
            ready, _, _ = select.select([self._master, self._wake_r], [], [], timeout)
            if self._wake_r in ready:
                break
            data = b""
            if self._master in ready:
                try:
                    data = os.read(self._master, 4096)
                except (BlockingIOError, OSError):
                    data = b""
            with self._lock:
                self._advance()
                for packet in decoder.feed(data) if data else ():
                    self.instructions_seen += 1
                    if self.wire_time:  # the instruction occupies the wire first
                        rx = (len(packet.params) + 6) * 10.0 / self.baudrate
                        self._bus_free = max(time.monotonic(), self._bus_free) + rx
                    try:
                        self._handle(packet)
                    except Exception:  # a simulator bug must not silence the whole chain
                        log.exception("simulated chain failed on packet %s", packet)
                self._flush_due()

    def _advance(self) -> None:
        now = time.monotonic()
        dt, self._last_step = now - self._last_step, now
        by_id = {s.id: s for s in self.servos}
        for s in self.servos:
            if s.id not in self._masters:
                s.step(dt)
        for slave_id, master_id in self._masters.items():
            if slave_id in by_id and master_id in by_id:
                by_id[slave_id].follow(by_id[master_id])

    def _flush_due(self) -> None:
        now = time.monotonic()
        while self._outbox and self._outbox[0][0] <= now:
            _, data = self._outbox.pop(0)
            try:
                os.write(self._master, data)
            except (BlockingIOError, OSError):
                pass  # nobody is reading: the bytes are lost, as on a real bus

    def _reply(self, servo: SimServo, error: int, params: bytes) -> None:
        sid = servo.id
        if self._take(sid, Fault.DROP):
            return
        pkt = bytearray(p.status(sid, error | servo.sticky_errors, params))
        if self._take(sid, Fault.BAD_CHECKSUM):
            pkt[-1] ^= 0x5A
        now = time.monotonic()
        due = now
        if self.wire_time:
            due = max(now, self._bus_free) + servo.mem[5] * 2e-6 + len(pkt) * 10.0 / self.baudrate
            self._bus_free = due
        if self._take(sid, Fault.LATE):
            due += self.late_s
        self._outbox.append((due, bytes(pkt)))
        self._outbox.sort(key=lambda item: item[0])

    def _take(self, servo_id: int, fault: Fault) -> bool:
        n = self._faults.get((servo_id, fault), 0)
        if n:
            self._faults[(servo_id, fault)] = n - 1
            return True
        return False

    def _targets(self, servo_id: int) -> list[SimServo]:
        """The servos a packet addressed to ``servo_id`` reaches (a frozen one takes one
        packet off its freeze count and is left out)."""
        hit = list(self.servos) if servo_id == p.BROADCAST_ID else [
            s for s in self.servos if s.id == servo_id]
        return [s for s in hit if not self._take(s.id, Fault.FREEZE)]

    def _write(self, servo: SimServo, address: int, data: bytes) -> int:
        error = servo.check_write(address, data)
        goal = servo.goal_in(address, data)
        if goal is not None:
            self._goals.append(GoalRecord(time.monotonic() - self._t0, servo.id, goal, error == 0))
        if not error:
            servo.write(address, data)
        return error

    def _handle(self, pkt: p.Packet) -> None:
        code, prm = pkt.code, pkt.params
        if code == p.SYNC_WRITE:
            if len(prm) < 2 or prm[1] == 0 or (len(prm) - 2) % (prm[1] + 1):
                return
            address, length = prm[0], prm[1]
            for i in range(2, len(prm), length + 1):
                for servo in self._targets(prm[i]):
                    data = bytes(prm[i + 1:i + 1 + length])
                    if servo.goal_in(address, data) is not None and self._take(
                            servo.id, Fault.IGNORE_GOALS):
                        continue
                    self._write(servo, address, data)
            return
        if code == p.BULK_READ:
            if len(prm) < 1 or (len(prm) - 1) % 3:
                return
            for i in range(1, len(prm), 3):
                length, sid, address = prm[i], prm[i + 1], prm[i + 2]
                for servo in self._targets(sid):
                    data = servo.read(address, length)
                    if data is None:
                        self._reply(servo, ERR_RANGE, b"")
                    else:
                        self._reply(servo, 0, data)
            return
        for servo in self._targets(pkt.id):
            error, params = self._execute(servo, code, prm)
            level = servo.get("status_return_level")
            answers = code == p.PING or level >= 2 or (level == 1 and code == p.READ)
            if pkt.id != p.BROADCAST_ID and answers and error is not None:
                self._reply(servo, error, params)

    def _execute(self, servo: SimServo, code: int, prm: bytes) -> tuple[int | None, bytes]:
        """Apply one instruction; returns (error bits, reply parameters)."""
        if code == p.PING:
            return 0, b""
        if code == p.READ:
            if len(prm) != 2:
                return ERR_INSTRUCTION, b""
            data = servo.read(prm[0], prm[1])
            return (ERR_RANGE, b"") if data is None else (0, data)
        if code in (p.WRITE, p.REG_WRITE):
            if len(prm) < 2:
                return ERR_INSTRUCTION, b""
            if code == p.WRITE:
                return self._write(servo, prm[0], bytes(prm[1:])), b""
            error = servo.check_write(prm[0], bytes(prm[1:]))
            if not error:
                servo.registered = (prm[0], bytes(prm[1:]))
            return error, b""
        if code == p.ACTION:
            if servo.registered is None:
                return ERR_INSTRUCTION, b""
            address, data = servo.registered
            servo.registered = None
            return self._write(servo, address, data), b""
        if code == p.RESET:
            servo.factory_reset(keep_id=True)
            return 0, b""
        return ERR_INSTRUCTION, b""


def goals_outside_limits(log: Sequence[GoalRecord], servo_map: ServoMap, lower: Sequence[float],
                         upper: Sequence[float], tol: float = RAD_PER_TICK
                         ) -> list[tuple[GoalRecord, str, float]]:
    """The goals in ``log`` written to joint servos of ``servo_map`` that map outside
    ``[lower - tol, upper + tol]`` (rad, in the map's joint order), with joint name and angle."""
    index = {j.id: (i, j) for i, j in enumerate(servo_map.joints)}
    bad = []
    for g in log:
        if g.servo_id in index:
            i, j = index[g.servo_id]
            q = float(ticks_to_rad(g.ticks, j.direction, j.zero_ticks))
            if not lower[i] - tol <= q <= upper[i] + tol:
                bad.append((g, j.name, q))
    return bad
