"""The parallel gripper as the grasp planner sees it: opening, fingers, palm, margins.

Dimensions are metres in the tool frame (origin = the grasp point, z =
approach out of the palm, y = closing direction, x = the fingers' width).
Justina's defaults come from the robot description (finger pivots 0.085 m
and tool point 0.165 m beyond the wrist centre, 0.02 x 0.012 m fingers,
MX-28 wrist servos forming the palm); the maximum opening, the finger length
and the three margins are ASSUMED until measured (thesis facts, section 2).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from optgrasp.errors import InvalidInput


@dataclass(frozen=True)
class Gripper:
    """A two-finger parallel gripper (metres).

    ``max_opening``: gap between the open fingertips' inner faces (ASSUMED 0.10);
    ``base_opening``: the gap at the finger pivots, which open by turning, so the
    gap narrows from the tips to the pivots (0.078: pivots 90 mm apart, minus a
    finger's thickness); ``finger_clearance``: the mechanical floor of the gap kept
    on each side of the object where it sits deepest in the open fingers (ASSUMED
    0.003: the hand gets there straight along its approach, so only the arm's
    tracking error of a few mm counts); ``clearance_sigmas``: the floor per side
    grows to this many standard deviations of the perceived half-width when that is
    larger (:meth:`side_floor`);
    ``finger_length``: pivot to fingertip (ASSUMED 0.09); ``finger_width``
    (along tool x) and ``finger_thickness`` (along y); ``tip_offset``: how far
    the fingertips reach past the grasp point along the approach;
    ``palm_width`` (x), ``palm_height`` (y), ``palm_depth`` (z): the box
    behind the fingers; ``table_clearance``: every part of
    the hand stays this high above the table (ASSUMED; above the margin that the
    trajectory check keeps for every link, so that a grasp at it passes); ``palm_clearance``:
    the gap kept between the palm and the object (ASSUMED); ``min_contact``: the
    fingers overlap the object by at least this much along the approach
    (ASSUMED); ``max_lever``: the fingers' closing axis passes at most this far
    from the object's centre, horizontally (ASSUMED 0.04: two MX-28 fingers at a
    lowered torque squeeze ~9 N, and in MuJoCo a 0.35-0.40 kg box held 8 cm
    from its centre turns out of the grip under its own weight).
    """

    max_opening: float = 0.10
    base_opening: float = 0.078
    finger_clearance: float = 0.003
    clearance_sigmas: float = 3.0
    finger_length: float = 0.09
    finger_width: float = 0.02
    finger_thickness: float = 0.012
    tip_offset: float = 0.01
    palm_width: float = 0.036
    palm_height: float = 0.14
    palm_depth: float = 0.036
    table_clearance: float = 0.004
    palm_clearance: float = 0.005
    min_contact: float = 0.004
    max_lever: float = 0.04

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InvalidInput(f"Gripper.{f.name} must be a finite number of metres, got {v!r}")
            object.__setattr__(self, f.name, float(v))
            if v < 0:
                raise InvalidInput(f"Gripper.{f.name} must be >= 0 m, got {v!r}")
        for name in ("max_opening", "finger_length", "finger_width", "finger_thickness",
                     "palm_width", "palm_height", "palm_depth", "max_lever"):
            if getattr(self, name) <= 0:
                raise InvalidInput(f"Gripper.{name} must be > 0 m, got {getattr(self, name)!r}")
        if 2.0 * self.finger_clearance >= self.max_opening:
            raise InvalidInput(f"Gripper.finger_clearance {self.finger_clearance} m per side "
                               f"leaves no opening of max_opening {self.max_opening} m")
        if self.base_opening > self.max_opening:
            raise InvalidInput(f"Gripper.base_opening {self.base_opening} m is wider than "
                               f"max_opening {self.max_opening} m")
        if self.tip_offset >= self.finger_length:
            raise InvalidInput(f"Gripper.tip_offset {self.tip_offset} m must be below "
                               f"finger_length {self.finger_length} m")

    @classmethod
    def from_dict(cls, values: Mapping[str, Any], where: str = "gripper") -> Gripper:
        """A gripper from a mapping of field names (e.g. a problem file's ``[gripper]`` table);
        unknown keys raise :class:`InvalidInput` naming ``where``."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise InvalidInput(f"{where}: unknown key(s) {unknown}; known: {sorted(known)}")
        return cls(**dict(values))

    def side_floor(self, width_sigma: float) -> float:
        """Least free clearance (m) kept on each side of an object whose perceived width has
        the standard deviation ``width_sigma`` (m; :attr:`~optgrasp.grasp.target.
        GraspTarget.width_sigma`): ``clearance_sigmas`` standard deviations of the
        half-width (a side's place relative to the box centre, where the fingers close),
        ``width_sigma / 2``, never below the mechanical ``finger_clearance``."""
        if not (math.isfinite(width_sigma) and width_sigma >= 0.0):
            raise InvalidInput(f"width_sigma must be a finite length >= 0 m, got {width_sigma!r}")
        return max(self.finger_clearance, 0.5 * self.clearance_sigmas * float(width_sigma))

    def widest(self, floor: float) -> float:
        """Widest object (m) the open fingertips take with ``floor`` (m) free on each side."""
        return self.max_opening - 2.0 * float(floor)

    def side_clearance(self, width: float, depth: float) -> float:
        """Free clearance (m) on each side of an object ``width`` m across whose near face is
        ``depth`` m behind the grasp point along the approach: the fingers' gap there (it
        narrows linearly from ``max_opening`` at the tips to ``base_opening`` at the pivots;
        the tips' gap ahead of them, the pivots' behind them) minus the width, halved."""
        from_tip = min(max(float(depth) + self.tip_offset, 0.0), self.finger_length)
        gap = self.max_opening - (self.max_opening - self.base_opening) * from_tip \
            / self.finger_length
        return 0.5 * (gap - float(width))

    @property
    def reach(self) -> float:
        """Distance (m) from the grasp point back to the finger roots (the palm's face)."""
        return self.finger_length - self.tip_offset

    def depth_limit(self, width: float, clearance: float | None = None) -> float:
        """How far (m) behind the grasp point, along the approach, the near face of an
        object ``width`` m across may reach: the palm keeps ``palm_clearance``, and the
        fingers, narrowing toward their pivots, keep ``clearance`` (m; default
        ``finger_clearance``) free on each side."""
        side = self.finger_clearance if clearance is None else float(clearance)
        need = float(width) + 2.0 * side - self.base_opening
        span = self.max_opening - self.base_opening
        if need <= 0.0:
            taper = 0.0
        elif span <= 0.0 or need > span:
            taper = math.inf
        else:
            taper = self.finger_length * need / span
        return self.reach - max(self.palm_clearance, taper)

    def palm_box(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(centre, half sizes) of the palm box in the tool frame."""
        centre = np.array([0.0, 0.0, -self.reach - self.palm_depth / 2])
        half = np.array([self.palm_width, self.palm_height, self.palm_depth]) / 2
        return centre, half

    def finger_boxes(self, opening: float | None = None) -> list[tuple[NDArray[np.float64],
                                                                       NDArray[np.float64]]]:
        """(centre, half sizes) of the two finger boxes (tool frame) at ``opening`` (m,
        default the maximum)."""
        w = self.max_opening if opening is None else float(opening)
        z = self.tip_offset - self.finger_length / 2
        half = np.array([self.finger_width, self.finger_thickness, self.finger_length]) / 2
        y = w / 2 + self.finger_thickness / 2
        return [(np.array([0.0, y, z]), half), (np.array([0.0, -y, z]), half)]

    def hand_points(self) -> NDArray[np.float64]:
        """Corners (tool frame, (24, 3)) of the open fingers and the palm, for table checks."""
        signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
        boxes = [self.palm_box()] + self.finger_boxes()
        return np.concatenate([c + signs * h for c, h in boxes])


JUSTINA_GRIPPER = Gripper()
