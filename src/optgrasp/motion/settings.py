"""Settings of the motion stage: kinematic limits and collision-check tolerances.

Defaults, per joint (rad, s):

* velocity: ``velocity_scale`` (0.5) times the servo's no-load speed from the
  URDF (MX-106 45 rpm = 4.71 rad/s, MX-64 6.60 rad/s, MX-28 5.76 rad/s); a
  loaded servo is slower than its no-load speed, and half of it leaves the
  position loop room to track.
* acceleration: 3 rad/s^2, about 20 units of the MX goal-acceleration register
  (8.583 deg/s^2 = 0.1498 rad/s^2 per unit; the register's maximum, 254 units,
  is about 38 rad/s^2). The shoulder is the bottleneck: the two MX-106 on
  joint 1 stall at 16.8 N.m and the worst static moment is 12.36 N.m, leaving
  about 4.4 N.m to accelerate roughly 0.5 kg.m^2 (the stretched 1.8 kg arm
  plus a small object), i.e. under 9 rad/s^2 at stall; 3 rad/s^2 keeps the
  servos well away from stall.
* jerk: 15 rad/s^3, so the acceleration ramps up in 0.2 s.
* near the object (pre-grasp -> grasp, lift) velocity, acceleration and jerk
  are multiplied by ``near_scale`` (0.3): the slow approach the thesis names
  as future work.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from optgrasp.collision.geometry import ARM_TABLE_MARGIN, FINGER_TABLE_MARGIN, OBJECT_MARGIN
from optgrasp.collision.obstacles import OBSTACLE_MARGIN
from optgrasp.errors import InvalidInput

#: MX goal-acceleration register: rad/s^2 per unit (8.583 deg/s^2).
MX_ACCELERATION_UNIT = math.radians(8.583)
#: Largest value of that register (the one below 255 = "no control").
MX_ACCELERATION_MAX_UNITS = 254

Scalar = float | Sequence[float]


def _positive(name: str, value: Scalar) -> float | tuple[float, ...]:
    """``value`` as a float or a tuple of floats, every entry finite and > 0."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"{name} must be a positive number or a sequence of them, "
                           f"got {value!r}") from exc
    if arr.ndim > 1 or arr.size == 0 or not np.all(np.isfinite(arr)) or not np.all(arr > 0):
        raise InvalidInput(f"{name} must be finite and > 0 (a number or one per joint), "
                           f"got {value!r}")
    return float(arr) if arr.ndim == 0 else tuple(float(x) for x in arr)


def _fraction(name: str, value: float) -> float:
    if not isinstance(value, (int, float)) or not (0.0 < value <= 1.0):
        raise InvalidInput(f"{name} must be a number in (0, 1], got {value!r}")
    return float(value)


def _non_negative(name: str, value: float) -> float:
    if not isinstance(value, (int, float)) or not (math.isfinite(value) and value >= 0.0):
        raise InvalidInput(f"{name} must be a finite number >= 0, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class MotionLimits:
    """Per-joint limits of every segment: velocity as a fraction of the servos'
    no-load speed, acceleration (rad/s^2) and jerk (rad/s^3) as one number or one
    per joint, and the factor applied to all three near the object."""

    velocity_scale: float = 0.5
    acceleration: Scalar = 3.0
    jerk: Scalar = 15.0
    near_scale: float = 0.3

    def __post_init__(self) -> None:
        object.__setattr__(self, "velocity_scale", _fraction("velocity_scale",
                                                             self.velocity_scale))
        object.__setattr__(self, "acceleration", _positive("acceleration", self.acceleration))
        object.__setattr__(self, "jerk", _positive("jerk", self.jerk))
        object.__setattr__(self, "near_scale", _fraction("near_scale", self.near_scale))

    def resolve(self, velocity_limit: NDArray[np.float64], near: bool = False
                ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(velocity, acceleration, jerk) arrays for a robot whose no-load speeds are
        ``velocity_limit`` (rad/s, one per joint); scaled by ``near_scale`` if ``near``."""
        nq = len(velocity_limit)
        v = np.asarray(velocity_limit, dtype=float) * self.velocity_scale
        if not np.all(np.isfinite(v) & (v > 0)):
            raise InvalidInput(f"the robot's velocity limits must be finite and > 0, "
                               f"got {np.asarray(velocity_limit).tolist()}")
        out = [v]
        for name in ("acceleration", "jerk"):
            value = getattr(self, name)
            arr = np.full(nq, value) if isinstance(value, float) else np.asarray(value)
            if arr.shape != (nq,):
                raise InvalidInput(f"{name} has {arr.size} entries but the robot has {nq} "
                                   f"joints: {value!r}")
            out.append(arr.astype(float))
        s = self.near_scale if near else 1.0
        return out[0] * s, out[1] * s, out[2] * s


@dataclass(frozen=True)
class MotionSettings:
    """Everything that shapes a pick trajectory.

    ``check_step`` (rad) is the largest joint motion between two configurations
    checked for collisions; ``table_margin``, ``arm_table_margin`` and
    ``object_margin`` (m) the smallest clearance accepted to the table for the
    fingers (and a carried object; 3 mm, below the 4 mm that the grasp planner
    keeps between the hand and the table, so that a grasp it plans passes), to
    the table for the other links (10 mm: position servos trail their set points
    by about 0.01 rad, 5-10 mm at the wrist) and to the object (arm links;
    fingers too before the final approach); ``obstacle_margin`` (m) the smallest clearance
    of every shape (fingers and a carried object included) to the other objects and to the
    unexplained points (:mod:`optgrasp.collision.obstacles`, whose clearances are
    conservative by up to a voxel's diagonal);
    ``carry_pad`` (m) grows a carried object's box on every side, against the other objects
    and the unexplained points, on the segments that carry it away from its spot (not
    ``near``): its pose in the hand is known only up to the perceived box's error and its
    slip in the grip (in the MuJoCo clutter trial a held book stood 20 mm off where the
    grasp put it, and its lower end struck a neighbour); the table, known as a plane, is
    checked against the box as held;
    ``gripper_time`` (s) the duration of the close-gripper segment;
    ``open_width`` and ``close_width`` (m, between the fingertips' inner faces) the gripper
    commands of the approach and the close segments (0.10 m is the assumed
    maximum opening of Justina's gripper).
    """

    limits: MotionLimits = field(default_factory=MotionLimits)
    check_step: float = 0.02
    table_margin: float = FINGER_TABLE_MARGIN
    arm_table_margin: float = ARM_TABLE_MARGIN
    object_margin: float = OBJECT_MARGIN
    obstacle_margin: float = OBSTACLE_MARGIN
    carry_pad: float = 0.02
    gripper_time: float = 1.0
    open_width: float = 0.10
    close_width: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.limits, MotionLimits):
            raise InvalidInput(f"limits must be a MotionLimits, got {type(self.limits).__name__}")
        step = self.check_step
        if not isinstance(step, (int, float)) or not (math.isfinite(step) and step > 0):
            raise InvalidInput(f"check_step must be a finite angle > 0 (rad), got {step!r}")
        for name in ("table_margin", "arm_table_margin", "object_margin", "obstacle_margin",
                     "carry_pad", "gripper_time",
                     "open_width", "close_width"):
            object.__setattr__(self, name, _non_negative(name, getattr(self, name)))
        if self.close_width > self.open_width:
            raise InvalidInput(f"close_width {self.close_width} m is wider than open_width "
                               f"{self.open_width} m")
