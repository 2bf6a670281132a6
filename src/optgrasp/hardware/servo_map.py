"""Servo map files: which Dynamixel drives which joint, loaded and validated from TOML.

A map has a ``[bus]`` table, one ``[[joints]]`` entry per arm joint (in
chain order) with an optional ``slave`` servo sharing the axis, and an
optional ``[gripper]`` with its finger servos. Unknown or missing keys and
wrong types raise :class:`ServoMapError` naming the key and the file.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from optgrasp.errors import InvalidInput
from optgrasp.hardware.protocol import MAX_ID
from optgrasp.hardware.servos import MAX_TICK, MODELS
from optgrasp.profile import JUSTINA


class ServoMapError(InvalidInput):
    """A servo map file that is missing, malformed or inconsistent."""


@dataclass(frozen=True)
class SlaveServo:
    """A slave servo following its joint's master through the sync cable."""

    id: int
    model: str
    reverse: bool


@dataclass(frozen=True)
class JointServo:
    """The servo of one joint: ``q = direction * (ticks - zero_ticks) * rad_per_tick``."""

    name: str
    id: int
    model: str
    direction: int
    zero_ticks: int
    slave: SlaveServo | None = None


@dataclass(frozen=True)
class FingerServo:
    """One gripper finger servo; angles as for joints."""

    name: str
    id: int
    model: str
    direction: int
    zero_ticks: int


@dataclass(frozen=True)
class GripperMap:
    """Gripper servos, finger angles (rad) open and closed, grip torque limit (0..1)."""

    servos: tuple[FingerServo, ...]
    open_rad: float
    closed_rad: float
    torque_limit: float


@dataclass(frozen=True)
class ServoMap:
    """A validated servo map."""

    baudrate: int
    return_delay_us: int
    joints: tuple[JointServo, ...]
    gripper: GripperMap | None
    source: str = "<memory>"

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def all_ids(self) -> tuple[int, ...]:
        """Every servo ID: joint masters, slaves, then gripper servos."""
        ids = [j.id for j in self.joints]
        ids += [j.slave.id for j in self.joints if j.slave]
        if self.gripper:
            ids += [f.id for f in self.gripper.servos]
        return tuple(ids)

    def models(self) -> dict[int, str]:
        """Servo ID -> model name for every servo of the map."""
        out = {j.id: j.model for j in self.joints}
        out.update({j.slave.id: j.slave.model for j in self.joints if j.slave})
        if self.gripper:
            out.update({f.id: f.model for f in self.gripper.servos})
        return out


#: fingertip gap (m) at the map's ``open_rad`` for a width command (ASSUMED, the simulated
#: gripper's widest opening, :data:`optgrasp.sim.driver.MAX_WIDTH`)
GRIPPER_MAX_WIDTH = 0.10


def gripper_angle(gripper: GripperMap, width: float) -> float:
    """Finger angle (rad, the map's frame) for a fingertip gap of ``width`` (m, 0 ..
    :data:`GRIPPER_MAX_WIDTH`): linear between ``closed_rad`` at 0 and ``open_rad`` at the
    widest (ASSUMED, as the map's angles are)."""
    number = isinstance(width, (int, float)) and not isinstance(width, bool)
    if not number or not math.isfinite(width) or not 0.0 <= width <= GRIPPER_MAX_WIDTH:
        raise InvalidInput(f"gripper width must be in [0, {GRIPPER_MAX_WIDTH}] m, got {width!r}")
    s = float(width) / GRIPPER_MAX_WIDTH
    return gripper.closed_rad + s * (gripper.open_rad - gripper.closed_rad)


def default_servo_map_path() -> Path:
    """Path of Justina's servo map (:data:`~optgrasp.profile.JUSTINA`'s, under ``models/``)."""
    here = Path(__file__).resolve()
    for candidate in (here.parents[3] / "models", here.parents[1] / "_models"):
        path = candidate / JUSTINA.servo_map
        if path.is_file():
            return path
    return here.parents[3] / "models" / JUSTINA.servo_map


_SCHEMA: dict[str, dict[str, tuple[type, ...]]] = {
    "top": {"bus": (dict,), "joints": (list,), "gripper": (dict,)},
    "bus": {"baudrate": (int,), "return_delay_us": (int,)},
    "joint": {"name": (str,), "id": (int,), "model": (str,), "direction": (int,),
              "zero_ticks": (int,), "slave": (dict,)},
    "slave": {"id": (int,), "model": (str,), "reverse": (bool,)},
    "gripper": {"servos": (list,), "open_rad": (float, int), "closed_rad": (float, int),
                "torque_limit": (float, int)},
    "finger": {"name": (str,), "id": (int,), "model": (str,), "direction": (int,),
               "zero_ticks": (int,)},
}
_OPTIONAL = {("top", "gripper"), ("joint", "slave")}


class _Checker:
    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, msg: str) -> ServoMapError:
        return ServoMapError(f"{self.source}: {msg}")

    def table(self, kind: str, data: Any, where: str) -> dict[str, Any]:
        if not isinstance(data, dict):
            raise self.fail(f"{where} must be a table, got {type(data).__name__}")
        schema = _SCHEMA[kind]
        for key in data:
            if key not in schema:
                raise self.fail(f"unknown key {where}.{key} (allowed: {', '.join(schema)})")
        for key, types in schema.items():
            if key not in data:
                if (kind, key) in _OPTIONAL:
                    continue
                raise self.fail(f"missing key {where}.{key}")
            value = data[key]
            ok = isinstance(value, types) and not (bool not in types and isinstance(value, bool))
            if not ok:
                names = " or ".join(t.__name__ for t in types)
                raise self.fail(f"{where}.{key} must be {names}, got {value!r}")
        return data

    def servo_fields(self, data: dict[str, Any], where: str) -> None:
        if not 0 <= data["id"] <= MAX_ID:
            raise self.fail(f"{where}.id must be in 0..{MAX_ID}, got {data['id']}")
        if data["model"] not in MODELS:
            raise self.fail(f"{where}.model {data['model']!r} is not one of {sorted(MODELS)}")
        if "direction" in data and data["direction"] not in (1, -1):
            raise self.fail(f"{where}.direction must be 1 or -1, got {data['direction']}")
        if "zero_ticks" in data and not 0 <= data["zero_ticks"] <= MAX_TICK:
            raise self.fail(
                f"{where}.zero_ticks must be in 0..{MAX_TICK}, got {data['zero_ticks']}"
            )


def parse_servo_map(data: dict[str, Any], source: str = "<memory>") -> ServoMap:
    """Validate an already parsed TOML document and build the :class:`ServoMap`."""
    c = _Checker(source)
    top = c.table("top", data, "servo map")
    bus = c.table("bus", top["bus"], "bus")
    if bus["baudrate"] <= 0:
        raise c.fail(f"bus.baudrate must be positive, got {bus['baudrate']}")
    if not 0 <= bus["return_delay_us"] <= 508 or bus["return_delay_us"] % 2:
        raise c.fail(
            f"bus.return_delay_us must be even and in 0..508, got {bus['return_delay_us']}"
        )
    if not top["joints"]:
        raise c.fail("joints must list at least one joint")
    joints = []
    for i, raw in enumerate(top["joints"]):
        where = f"joints[{i}]"
        j = c.table("joint", raw, where)
        c.servo_fields(j, where)
        slave = None
        if "slave" in j:
            s = c.table("slave", j["slave"], f"{where}.slave")
            c.servo_fields(s, f"{where}.slave")
            if not MODELS[s["model"]].has_drive_mode or not MODELS[j["model"]].has_drive_mode:
                raise c.fail(f"{where}.slave: master/slave needs models with a drive mode (MX-106)")
            slave = SlaveServo(s["id"], s["model"], s["reverse"])
        joints.append(JointServo(j["name"], j["id"], j["model"], j["direction"],
                                 j["zero_ticks"], slave))
    gripper = None
    if "gripper" in top:
        g = c.table("gripper", top["gripper"], "gripper")
        if not g["servos"]:
            raise c.fail("gripper.servos must list at least one servo")
        fingers = []
        for i, raw in enumerate(g["servos"]):
            f = c.table("finger", raw, f"gripper.servos[{i}]")
            c.servo_fields(f, f"gripper.servos[{i}]")
            fingers.append(FingerServo(f["name"], f["id"], f["model"], f["direction"],
                                       f["zero_ticks"]))
        if not 0.0 <= g["torque_limit"] <= 1.0:
            raise c.fail(f"gripper.torque_limit must be in [0, 1], got {g['torque_limit']}")
        gripper = GripperMap(tuple(fingers), float(g["open_rad"]), float(g["closed_rad"]),
                             float(g["torque_limit"]))
    smap = ServoMap(bus["baudrate"], bus["return_delay_us"], tuple(joints), gripper, source)
    ids = list(smap.all_ids)
    dupes = sorted({i for i in ids if ids.count(i) > 1})
    if dupes:
        raise c.fail(f"servo ID(s) {dupes} appear more than once")
    names = list(smap.joint_names)
    if len(set(names)) != len(names):
        raise c.fail(f"joint names must be unique, got {names}")
    return smap


def load_servo_map(path: str | Path | None = None) -> ServoMap:
    """Load and validate a servo map TOML file (default: :func:`default_servo_map_path`)."""
    path = Path(path) if path is not None else default_servo_map_path()
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise ServoMapError(f"servo map file {str(path)!r} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise ServoMapError(f"{path}: not valid TOML: {exc}") from None
    return parse_servo_map(data, str(path))
