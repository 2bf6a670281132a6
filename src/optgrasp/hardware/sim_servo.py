"""One simulated Dynamixel MX servo: its control table and a first-order motion model.

Positions are in ticks. With torque on and joint mode, the servo moves
toward its goal at the moving speed (0 = the model's no-load speed). A slave
(drive mode bit 1) ignores its goal and copies its master's position,
mirrored about the centre when its reverse bit is set.
"""

from __future__ import annotations

import math

from optgrasp.hardware.servos import (
    CENTER_TICK,
    DRIVE_MODE_REVERSE,
    DRIVE_MODE_SLAVE,
    MAX_TICK,
    RPM_PER_SPEED_UNIT,
    TICKS_PER_TURN,
    ServoModel,
    signed_to_register,
)

ERR_ANGLE_LIMIT = 1 << 1
ERR_OVERHEATING = 1 << 2
ERR_RANGE = 1 << 3
ERR_OVERLOAD = 1 << 5
ERR_INSTRUCTION = 1 << 6

_GOAL = 30
_TORQUE = 24


class SimServo:
    """Control table and motion state of one servo."""

    def __init__(self, model: ServoModel, servo_id: int, position: float = CENTER_TICK) -> None:
        self.model = model
        self._writable = bytearray(model.table_size)
        for reg in model.table.values():
            if reg.writable:
                self._writable[reg.address:reg.address + reg.size] = b"\x01" * reg.size
        self.mem = bytearray(model.table_size)
        self.position = float(position)
        self.velocity = 0.0  # ticks/s, signed
        self.sticky_errors = 0
        self.stalled = False  # a blocked shaft: the servo answers but does not move
        self.registered: tuple[int, bytes] | None = None
        self.factory_reset(keep_id=False)
        self.set("id", servo_id)
        self.set("goal_position", round(position))

    # --- registers -------------------------------------------------------------
    def get(self, name: str) -> int:
        reg = self.model.register(name)
        return int.from_bytes(self.mem[reg.address:reg.address + reg.size], "little")

    def set(self, name: str, value: int) -> None:
        reg = self.model.register(name)
        self.mem[reg.address:reg.address + reg.size] = int(value).to_bytes(reg.size, "little")

    @property
    def id(self) -> int:
        return self.mem[3]

    @property
    def drive_mode(self) -> int:
        return self.get("drive_mode") if self.model.has_drive_mode else 0

    @property
    def is_slave(self) -> bool:
        return bool(self.drive_mode & DRIVE_MODE_SLAVE)

    def factory_reset(self, keep_id: bool = True) -> None:
        """Restore factory defaults (keeping the ID and baud rate when ``keep_id``)."""
        servo_id, baud = (self.mem[3], self.mem[4]) if keep_id else (1, 34)
        for reg in self.model.table.values():
            self.set(reg.name, reg.default)
        self.set("model_number", self.model.model_number)
        self.mem[3], self.mem[4] = servo_id, baud
        self.set("goal_position", round(self.position))
        self.registered = None

    def read(self, address: int, length: int) -> bytes | None:
        """Bytes at ``address``, or None if the range leaves the table."""
        if address + length > len(self.mem):
            return None
        self._publish()
        return bytes(self.mem[address:address + length])

    def check_write(self, address: int, data: bytes) -> int:
        """Error bits a write would raise (0 if it may be applied)."""
        end = address + len(data)
        if end > len(self.mem) or not all(self._writable[address:end]):
            return ERR_RANGE
        if address <= _GOAL + 1 and end > _GOAL:
            goal = self._goal_after(address, data)
            cw, ccw = self.get("cw_angle_limit"), self.get("ccw_angle_limit")
            if (cw or ccw) and not cw <= goal <= ccw:
                return ERR_ANGLE_LIMIT
        return 0

    def goal_in(self, address: int, data: bytes) -> int | None:
        """The goal position a write would set, if it touches the goal register."""
        if address <= _GOAL + 1 and address + len(data) > _GOAL:
            return self._goal_after(address, data)
        return None

    def _goal_after(self, address: int, data: bytes) -> int:
        mem = bytearray(self.mem[_GOAL:_GOAL + 2])
        for i, byte in enumerate(data):
            if _GOAL <= address + i < _GOAL + 2:
                mem[address + i - _GOAL] = byte
        return int.from_bytes(mem, "little")

    def write(self, address: int, data: bytes) -> None:
        """Apply a write already accepted by :meth:`check_write`."""
        self.mem[address:address + len(data)] = data
        if self.goal_in(address, data) is not None:
            self.mem[_TORQUE] = 1  # writing a goal turns the torque on

    # --- motion ----------------------------------------------------------------
    @property
    def max_speed_ticks(self) -> float:
        return self.model.no_load_rpm * TICKS_PER_TURN / 60.0

    def step(self, dt: float) -> None:
        """Advance the motion by ``dt`` seconds (masters; slaves use :meth:`follow`)."""
        if self.sticky_errors & self.get("shutdown"):
            self.mem[_TORQUE] = 0
        cw, ccw = self.get("cw_angle_limit"), self.get("ccw_angle_limit")
        if not self.mem[_TORQUE] or not (cw or ccw) or dt <= 0 or self.stalled:
            self.velocity = 0.0
            return
        units = self.get("moving_speed") & 0x3FF
        speed = self.max_speed_ticks
        if units:  # 0 = no speed control
            speed = min(speed, units * RPM_PER_SPEED_UNIT * TICKS_PER_TURN / 60.0)
        err = self.get("goal_position") - self.position
        move = math.copysign(min(abs(err), speed * dt), err)
        self.position += move
        self.velocity = move / dt

    def follow(self, master: SimServo) -> None:
        """Copy the master's axis position (shared shaft)."""
        pos = master.position
        if self.drive_mode & DRIVE_MODE_REVERSE:
            pos = TICKS_PER_TURN - pos
        self.position = min(max(pos, 0.0), float(MAX_TICK))
        vel = master.velocity
        self.velocity = -vel if self.drive_mode & DRIVE_MODE_REVERSE else vel

    def _publish(self) -> None:
        self.set("present_position", round(min(max(self.position, 0.0), MAX_TICK)))
        units = self.velocity * 60.0 / (TICKS_PER_TURN * RPM_PER_SPEED_UNIT)
        self.set("present_speed", int(signed_to_register(units)))
        self.set("present_load", int(signed_to_register(0.0)))
        pending = abs(self.get("goal_position") - self.position) > 0.5
        moving = abs(self.velocity) > 0 or (self.mem[_TORQUE] and not self.is_slave and pending)
        self.set("moving", int(bool(moving)))
        self.set("registered", int(self.registered is not None))
