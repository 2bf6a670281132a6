"""Dynamixel MX-106 / MX-64 / MX-28 control tables (Protocol 1.0) and unit conversions.

Positions: 4096 ticks per turn (0.088 deg per tick), tick 2048 at the
centre. Speeds: 0.114 rpm per unit. Present speed and load carry the
direction in bit 10 (set = clockwise); load is 0.1 % of the maximum torque per unit.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgrasp.errors import InvalidInput

TICKS_PER_TURN = 4096
MAX_TICK = TICKS_PER_TURN - 1
CENTER_TICK = 2048
RAD_PER_TICK = 2.0 * math.pi / TICKS_PER_TURN
RPM_PER_SPEED_UNIT = 0.114
RAD_S_PER_SPEED_UNIT = RPM_PER_SPEED_UNIT * 2.0 * math.pi / 60.0
MAX_SPEED_UNIT = 1023
LOAD_PER_UNIT = 0.001
DIRECTION_BIT = 1 << 10


@dataclass(frozen=True)
class Register:
    """One control-table entry: ``address`` and ``size`` in bytes."""

    name: str
    address: int
    size: int
    writable: bool
    eeprom: bool
    default: int = 0


def _table(*extra: Register) -> dict[str, Register]:
    regs = [
        Register("model_number", 0, 2, False, True),
        Register("firmware_version", 2, 1, False, True, 36),
        Register("id", 3, 1, True, True, 1),
        Register("baud_rate", 4, 1, True, True, 34),
        Register("return_delay_time", 5, 1, True, True, 250),
        Register("cw_angle_limit", 6, 2, True, True, 0),
        Register("ccw_angle_limit", 8, 2, True, True, MAX_TICK),
        Register("temperature_limit", 11, 1, True, True, 80),
        Register("min_voltage_limit", 12, 1, True, True, 60),
        Register("max_voltage_limit", 13, 1, True, True, 160),
        Register("max_torque", 14, 2, True, True, 1023),
        Register("status_return_level", 16, 1, True, True, 2),
        Register("alarm_led", 17, 1, True, True, 36),
        Register("shutdown", 18, 1, True, True, 36),
        Register("multi_turn_offset", 20, 2, True, True, 0),
        Register("resolution_divider", 22, 1, True, True, 1),
        Register("torque_enable", 24, 1, True, False, 0),
        Register("led", 25, 1, True, False, 0),
        Register("d_gain", 26, 1, True, False, 0),
        Register("i_gain", 27, 1, True, False, 0),
        Register("p_gain", 28, 1, True, False, 32),
        Register("goal_position", 30, 2, True, False),
        Register("moving_speed", 32, 2, True, False, 0),
        Register("torque_limit", 34, 2, True, False, 1023),
        Register("present_position", 36, 2, False, False),
        Register("present_speed", 38, 2, False, False),
        Register("present_load", 40, 2, False, False),
        Register("present_voltage", 42, 1, False, False, 120),
        Register("present_temperature", 43, 1, False, False, 32),
        Register("registered", 44, 1, False, False, 0),
        Register("moving", 46, 1, False, False, 0),
        Register("lock", 47, 1, True, False, 0),
        Register("punch", 48, 2, True, False, 0),
        Register("goal_acceleration", 73, 1, True, False, 0),
        *extra,
    ]
    return {r.name: r for r in sorted(regs, key=lambda r: r.address)}


_CURRENT_CONTROL = (
    Register("current", 68, 2, True, False, 2048),
    Register("torque_control_mode", 70, 1, True, False, 0),
    Register("goal_torque", 71, 2, True, False, 0),
)


@dataclass(frozen=True)
class ServoModel:
    """A Dynamixel model: its model number, control table and datasheet figures (12 V)."""

    name: str
    model_number: int
    stall_torque_nm: float
    no_load_rpm: float
    table: dict[str, Register] = field(repr=False)

    @property
    def has_drive_mode(self) -> bool:
        """Whether the model has the drive-mode register (master/slave, reverse)."""
        return "drive_mode" in self.table

    @property
    def table_size(self) -> int:
        """Bytes spanned by the control table, from address 0."""
        return max(r.address + r.size for r in self.table.values())

    def register(self, name: str) -> Register:
        """The register called ``name``; InvalidInput if this model lacks it."""
        try:
            return self.table[name]
        except KeyError:
            raise InvalidInput(f"{self.name} has no register {name!r}") from None

    def at(self, address: int) -> Register | None:
        """The register starting at ``address``, if any."""
        for reg in self.table.values():
            if reg.address == address:
                return reg
        return None

    @property
    def max_speed_rad_s(self) -> float:
        """No-load speed in rad/s."""
        return self.no_load_rpm * 2.0 * math.pi / 60.0


MODELS: dict[str, ServoModel] = {
    "MX-106": ServoModel(
        "MX-106", 320, 8.4, 45.0,
        _table(Register("drive_mode", 10, 1, True, True, 0), *_CURRENT_CONTROL),
    ),
    "MX-64": ServoModel("MX-64", 310, 6.0, 63.0, _table(*_CURRENT_CONTROL)),
    "MX-28": ServoModel("MX-28", 29, 2.5, 55.0, _table()),
}

MODELS_BY_NUMBER: dict[int, ServoModel] = {m.model_number: m for m in MODELS.values()}

DRIVE_MODE_REVERSE = 0x01
DRIVE_MODE_SLAVE = 0x02


def get_model(name: str) -> ServoModel:
    """The servo model called ``name`` (e.g. ``"MX-106"``)."""
    try:
        return MODELS[name]
    except KeyError:
        raise InvalidInput(f"unknown servo model {name!r}; known: {sorted(MODELS)}") from None


def model_name(model_number: int) -> str:
    """Readable name of a model number, e.g. 320 -> ``"MX-106"``."""
    model = MODELS_BY_NUMBER.get(model_number)
    return model.name if model else f"unknown model {model_number}"


def rad_to_ticks(q: ArrayLike, direction: ArrayLike = 1,
                 zero: ArrayLike = CENTER_TICK) -> NDArray[np.int64]:
    """Joint angles (rad) to goal-position ticks: ``zero + direction * q / RAD_PER_TICK``.

    Raises InvalidInput if a result falls outside 0..4095.
    """
    q = np.asarray(q, dtype=float)
    ticks = np.rint(np.asarray(zero) + np.asarray(direction) * q / RAD_PER_TICK)
    bad = ~np.isfinite(ticks) | (ticks < 0) | (ticks > MAX_TICK)
    if np.any(bad):
        bad_q = q[bad] if q.ndim else q
        raise InvalidInput(f"angle(s) {bad_q} rad map outside ticks 0..{MAX_TICK}")
    return ticks.astype(np.int64)


def ticks_to_rad(ticks: ArrayLike, direction: ArrayLike = 1,
                 zero: ArrayLike = CENTER_TICK) -> NDArray[np.float64]:
    """Position ticks to joint angles (rad), inverse of :func:`rad_to_ticks`."""
    ticks = np.asarray(ticks, dtype=float)
    return (ticks - np.asarray(zero)) * RAD_PER_TICK / np.asarray(direction)


def rad_s_to_speed(qd: ArrayLike) -> NDArray[np.int64]:
    """Joint speed magnitude (rad/s) to moving-speed units 1..1023.

    Zero means "no speed control" to the servo, so tiny speeds map to 1.
    Raises InvalidInput above the 1023-unit maximum (about 12.2 rad/s).
    """
    qd = np.abs(np.asarray(qd, dtype=float))
    units = np.rint(qd / RAD_S_PER_SPEED_UNIT)
    bad = ~np.isfinite(units) | (units > MAX_SPEED_UNIT)
    if np.any(bad):
        bad_qd = qd[bad] if qd.ndim else qd
        raise InvalidInput(f"speed(s) {bad_qd} rad/s exceed {MAX_SPEED_UNIT} units")
    return np.maximum(units, 1).astype(np.int64)


def speed_to_rad_s(units: ArrayLike, direction: ArrayLike = 1) -> NDArray[np.float64]:
    """Present-speed register value (bit 10 = clockwise) to joint speed in rad/s."""
    units = np.asarray(units, dtype=np.int64)
    signed = np.where(units & DIRECTION_BIT, -(units & 0x3FF), units & 0x3FF)
    return signed * RAD_S_PER_SPEED_UNIT * np.asarray(direction)


def signed_to_register(value: ArrayLike) -> NDArray[np.int64]:
    """Signed magnitude (counter-clockwise positive) to the bit-10 direction encoding."""
    value = np.asarray(np.rint(value), dtype=np.int64)
    mag = np.minimum(np.abs(value), 0x3FF)
    return np.where(value < 0, mag | DIRECTION_BIT, mag)


def load_to_fraction(units: ArrayLike, direction: ArrayLike = 1) -> NDArray[np.float64]:
    """Present-load register value to a signed fraction of the maximum torque (-1..1)."""
    units = np.asarray(units, dtype=np.int64)
    signed = np.where(units & DIRECTION_BIT, -(units & 0x3FF), units & 0x3FF)
    return signed * LOAD_PER_UNIT * np.asarray(direction)


def fraction_to_torque_limit(fraction: float) -> int:
    """Torque limit as a fraction of the maximum torque (0..1) to register units 0..1023."""
    number = isinstance(fraction, numbers.Real) and not isinstance(fraction, bool)
    if not (number and math.isfinite(fraction) and 0.0 <= fraction <= 1.0):
        raise InvalidInput(f"torque limit must be a fraction in [0, 1], got {fraction!r}")
    return int(round(fraction * 1023))


def shared_register(name: str) -> Register:
    """The register ``name`` of every model in :data:`MODELS` that has it; InvalidInput when
    no model has it or the models disagree on its address or size."""
    regs = [m.table[name] for m in MODELS.values() if name in m.table]
    if not regs:
        raise InvalidInput(f"no servo model has a register {name!r}")
    if len({(r.address, r.size) for r in regs}) > 1:
        raise InvalidInput(f"servo models disagree on the address of {name!r}")
    return regs[0]
