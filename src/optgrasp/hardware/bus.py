"""A Dynamixel Protocol 1.0 bus over pyserial: ping, read, write, sync write, bulk read.

Each transaction flushes stale input, sends one instruction packet and waits
for the expected status packets until a deadline computed from the bytes on
the wire, the baud rate, the servos' return delay and the port latency.
Missing, corrupt or malformed replies are retried a bounded number of times,
then raise :class:`~optgrasp.errors.BusTimeout` naming the servo; error bits
in a status packet raise :class:`~optgrasp.errors.ServoError` at once.
"""

from __future__ import annotations

import logging
import os
import select
import termios
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Self

import serial

from optgrasp.errors import BusError, BusTimeout, InvalidInput, ServoError
from optgrasp.hardware import protocol as p

log = logging.getLogger(__name__)

#: Bits per byte on the wire: start, 8 data, stop.
BITS_PER_BYTE = 10
#: Port latency assumed when the FTDI latency timer cannot be read (seconds).
DEFAULT_LATENCY_S = 0.004


class PortError(BusError, InvalidInput):
    """The serial port cannot be opened (missing device, no permission, busy)."""


@dataclass(frozen=True)
class BusStats:
    """Counters since the bus was opened."""

    transactions: int
    retries: int
    timeouts: int
    bytes_sent: int
    bytes_received: int
    corrupt_bytes: int
    bad_checksums: int
    stray_packets: int


def ftdi_latency_timer_ms(port: str) -> int | None:
    """The FTDI USB latency timer of ``port`` in ms (sysfs), or None if it is not an FTDI port.

    The default of 16 ms dominates every round trip; set it to 1 ms with
    ``echo 1 > /sys/bus/usb-serial/devices/ttyUSB0/latency_timer``.
    """
    name = Path(os.path.realpath(port)).name
    path = Path("/sys/bus/usb-serial/devices") / name / "latency_timer"
    try:
        return int(path.read_text().strip())
    except (OSError, ValueError):
        return None


class DynamixelBus:
    """One Protocol 1.0 serial bus.

    ``latency_s`` is the port's receive latency (default: the FTDI latency
    timer when readable, else 4 ms); ``return_delay_s`` the largest return
    delay of the servos (0 after :class:`ArmDriver` configured them; the
    factory default is 500 us); ``retries`` the extra attempts per transaction.
    """

    def __init__(
        self,
        port: str,
        baudrate: int = 1_000_000,
        *,
        latency_s: float | None = None,
        return_delay_s: float = 0.0005,
        margin_s: float = 0.002,
        retries: int = 2,
        status_return_level: int = 2,
    ) -> None:
        if not isinstance(port, str) or not port:
            raise InvalidInput(f"port must be a device path such as '/dev/ttyUSB0', got {port!r}")
        if isinstance(baudrate, bool) or not isinstance(baudrate, int) or baudrate <= 0:
            raise InvalidInput(f"baudrate must be a positive integer, got {baudrate!r}")
        if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
            raise InvalidInput(f"retries must be a non-negative integer, got {retries!r}")
        for name, value in (("return_delay_s", return_delay_s), ("margin_s", margin_s),
                            ("latency_s", 0.0 if latency_s is None else latency_s)):
            if not (isinstance(value, (int, float)) and 0.0 <= value < 10.0):
                raise InvalidInput(f"{name} must be in [0, 10) s, got {value!r}")
        if status_return_level not in (0, 1, 2):
            raise InvalidInput(
                f"status_return_level must be 0, 1 or 2, got {status_return_level!r}"
            )
        self.port = port
        self.baudrate = baudrate
        self.retries = retries
        self.return_delay_s = float(return_delay_s)
        self.margin_s = float(margin_s)
        self.status_return_level = status_return_level
        ftdi = ftdi_latency_timer_ms(port)
        if ftdi is not None and ftdi > 1:
            log.warning("FTDI latency timer of %s is %d ms; set it to 1 ms for fast loops",
                        port, ftdi)
        if latency_s is None:
            latency_s = ftdi * 1e-3 if ftdi is not None else DEFAULT_LATENCY_S
        self.latency_s = float(latency_s)
        try:
            self._ser = serial.Serial(port, baudrate, timeout=0, write_timeout=1.0)
        except (serial.SerialException, OSError, ValueError, termios.error) as exc:
            raise PortError(f"cannot open serial port {port!r} at {baudrate} bps: {exc}") from None
        self._fd = self._ser.fileno() if hasattr(self._ser, "fileno") else None
        self._decoder = p.PacketDecoder()
        self._lock = threading.Lock()
        self._n = dict.fromkeys(("transactions", "retries", "timeouts", "bytes_sent",
                                 "bytes_received", "stray_packets"), 0)

    # --- lifecycle --------------------------------------------------------------------
    def close(self) -> None:
        """Close the port."""
        self._ser.close()

    @property
    def is_open(self) -> bool:
        return bool(self._ser.is_open)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def stats(self) -> BusStats:
        """A snapshot of the counters."""
        return BusStats(**self._n, corrupt_bytes=self._decoder.discarded_bytes,
                        bad_checksums=self._decoder.bad_checksums)

    # --- timing --------------------------------------------------------------------------
    def wire_time(self, n_bytes: int) -> float:
        """Seconds that ``n_bytes`` take on the wire at the bus's baud rate."""
        return n_bytes * BITS_PER_BYTE / self.baudrate

    def timeout_for(self, tx_bytes: int, rx_bytes: int, n_replies: int = 1) -> float:
        """Deadline (s after the write) for ``n_replies`` replies totalling ``rx_bytes``."""
        return (self.wire_time(tx_bytes + rx_bytes) + n_replies * self.return_delay_s
                + self.latency_s + self.margin_s)

    # --- instructions ------------------------------------------------------------------
    def ping(self, servo_id: int) -> None:
        """PING one servo; BusTimeout if it does not answer."""
        self._transact(p.ping(servo_id), [(servo_id, 0)])

    def read(self, servo_id: int, address: int, length: int, *,
             retries: int | None = None) -> bytes:
        """READ ``length`` bytes at ``address`` of one servo (``retries``: extra attempts,
        default the bus's)."""
        return self._transact(p.read(servo_id, address, length), [(servo_id, length)],
                              retries)[servo_id]

    def read_int(self, servo_id: int, address: int, size: int) -> int:
        """READ an unsigned little-endian register of ``size`` bytes."""
        return int.from_bytes(self.read(servo_id, address, size), "little")

    def write(self, servo_id: int, address: int, data: bytes | Sequence[int]) -> None:
        """WRITE ``data`` at ``address``; waits for the status unless broadcast."""
        self._transact(p.write(servo_id, address, data), self._write_reply(servo_id))

    def write_int(self, servo_id: int, address: int, size: int, value: int) -> None:
        """WRITE an unsigned little-endian register of ``size`` bytes."""
        if not 0 <= value < 1 << (8 * size):
            raise InvalidInput(f"value {value} does not fit a {size}-byte register at {address}")
        self.write(servo_id, address, int(value).to_bytes(size, "little"))

    def reg_write(self, servo_id: int, address: int, data: bytes | Sequence[int]) -> None:
        """REG_WRITE (applied on the next ACTION)."""
        self._transact(p.reg_write(servo_id, address, data), self._write_reply(servo_id))

    def action(self, servo_id: int = p.BROADCAST_ID) -> None:
        """ACTION: apply registered writes."""
        self._transact(p.action(servo_id), self._write_reply(servo_id))

    def sync_write(self, address: int, length: int,
                   data: Mapping[int, bytes | Sequence[int]]) -> None:
        """SYNC_WRITE ``length`` bytes at ``address`` to several servos in one packet (no reply)."""
        self._transact(p.sync_write(address, length, data), [])

    def bulk_read(self, requests: Sequence[tuple[int, int, int]]) -> dict[int, bytes]:
        """BULK_READ ``(id, address, length)`` triples in one packet; returns ID -> bytes."""
        packet = p.bulk_read(requests)
        return self._transact(packet, [(sid, length) for sid, _, length in requests])

    def _write_reply(self, servo_id: int) -> list[tuple[int, int]]:
        if servo_id == p.BROADCAST_ID or self.status_return_level < 2:
            return []
        return [(servo_id, 0)]

    # --- transactions ----------------------------------------------------------------------
    def _transact(self, packet: bytes, expect: list[tuple[int, int]],
                  retries: int | None = None) -> dict[int, bytes]:
        retries = self.retries if retries is None else retries
        rx_bytes = sum(6 + n for _, n in expect)
        timeout = self.timeout_for(len(packet), rx_bytes, len(expect))
        with self._lock:
            if not self._ser.is_open:
                raise BusError(f"serial port {self.port!r} is closed")
            self._n["transactions"] += 1
            reason = ""
            for attempt in range(retries + 1 if expect else 1):
                if attempt:
                    self._n["retries"] += 1
                self._send(packet)
                if not expect:
                    return {}
                got, reason = self._receive(expect, time.monotonic() + timeout)
                if len(got) == len(expect):
                    for sid, _ in expect:
                        if got[sid].error:
                            raise ServoError(sid, got[sid].error)
                    return {sid: got[sid].params for sid, _ in expect}
            self._n["timeouts"] += 1
            missing = next(sid for sid, _ in expect if sid not in got)
            raise BusTimeout(missing, timeout, f"{retries + 1} attempt(s); {reason}")

    def _send(self, packet: bytes) -> None:
        try:
            self._ser.reset_input_buffer()
            self._decoder.clear()
            self._ser.write(packet)
        except (serial.SerialException, OSError, termios.error) as exc:
            raise BusError(f"writing to serial port {self.port!r} failed: {exc}") from None
        self._n["bytes_sent"] += len(packet)

    def _receive(self, expect: list[tuple[int, int]],
                 deadline: float) -> tuple[dict[int, p.Packet], str]:
        wanted = dict(expect)
        self._decoder.max_params = max(wanted.values())
        got: dict[int, p.Packet] = {}
        bad_before = self._decoder.bad_checksums
        notes: list[str] = []
        while len(got) < len(wanted):
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            data = self._read_some(remaining)
            if not data:
                continue
            self._n["bytes_received"] += len(data)
            for pkt in self._decoder.feed(data):
                if pkt.id not in wanted or pkt.id in got:
                    self._n["stray_packets"] += 1
                elif len(pkt.params) != wanted[pkt.id] and not pkt.error:
                    notes.append(
                        f"ID {pkt.id} sent {len(pkt.params)} bytes, expected {wanted[pkt.id]}"
                    )
                else:
                    got[pkt.id] = pkt
        bad = self._decoder.bad_checksums - bad_before
        if bad:
            notes.append(f"{bad} packet(s) with a bad checksum discarded")
        return got, "; ".join(notes) or "no reply"

    def _read_some(self, remaining: float) -> bytes:
        try:
            if self._fd is not None:
                ready, _, _ = select.select([self._fd], [], [], remaining)
                if not ready:
                    return b""
            else:
                time.sleep(min(remaining, 1e-4))
            return self._ser.read(max(1, self._ser.in_waiting))
        except (serial.SerialException, OSError, termios.error) as exc:
            raise BusError(f"reading from serial port {self.port!r} failed: {exc}") from None
