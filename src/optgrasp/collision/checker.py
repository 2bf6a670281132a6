"""Clearance tests of arm configurations and straight joint-space lines against the whole scene.

:class:`ArmChecker` composes the table (a plane or a box), the target object's
box, the other objects and unexplained points (:mod:`optgrasp.collision.obstacles`)
and an optional object held in the gripper (a shape attached to the last joint,
:func:`~optgrasp.collision.geometry.attached_box`). A straight line in joint
space is checked on configurations close enough that no shape moves more than
``resolution`` between two of them. Joint values in rad, distances in m, the
scene in the robot's base frame.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from optgrasp.collision import geometry as col
from optgrasp.collision.geometry import (
    ARM_TABLE_MARGIN,
    FINGER_TABLE_MARGIN,
    OBJECT_MARGIN,
    ArmGeometry,
    Shape,
    table_margins,
)
from optgrasp.collision.obstacles import OBSTACLE_MARGIN, Obstacles, as_obstacles
from optgrasp.collision.selfcollision import SELF_MARGIN, SelfCollision
from optgrasp.errors import InvalidInput

#: configurations checked together by :meth:`ArmChecker.clear`
_BATCH = 64


def _coarse_to_fine(n: int) -> NDArray[np.int64]:
    """A permutation of ``range(n)`` that visits the indices in bit-reversed order (0, the
    middle, the quarters, ...), so any prefix is spread evenly over the range."""
    bits = max(int(n - 1).bit_length(), 1)
    k = np.arange(1 << bits)
    rev = np.zeros_like(k)
    for b in range(bits):
        rev |= ((k >> b) & 1) << (bits - 1 - b)
    return rev[rev < n]


def _margin(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
            math.isfinite(value) and value >= 0):
        raise InvalidInput(f"{name} must be a finite length >= 0 (m), got {value!r}")
    return float(value)


class ArmChecker:
    """Whether the arm (and what it holds) keeps its margins (m) at configurations and
    along straight joint-space lines.

    ``table``: a plane or a box (see :func:`~optgrasp.collision.geometry.as_obstacle`),
    kept ``table_margin`` off by the fingers and the held object, ``arm_table_margin`` by
    the other links; ``target``: the object's box, kept ``object_margin`` off by every
    arm shape (not the held object); ``obstacles``: the other objects and unexplained
    points, kept ``obstacle_margin`` off by every shape, the held one included; ``held``:
    a :class:`~optgrasp.collision.geometry.Shape` attached to the arm's last joint;
    ``self_collision``: the robot's own links, kept ``self_margin`` apart (None: not
    checked). ``lines`` counts the lines checked.
    """

    def __init__(self, geometry: ArmGeometry, *, table: Any = None, target: Any = None,
                 obstacles: Any = None, held: Shape | None = None,
                 table_margin: float = FINGER_TABLE_MARGIN,
                 arm_table_margin: float = ARM_TABLE_MARGIN,
                 object_margin: float = OBJECT_MARGIN,
                 obstacle_margin: float = OBSTACLE_MARGIN, resolution: float = 0.005,
                 self_collision: SelfCollision | None = None,
                 self_margin: float = SELF_MARGIN) -> None:
        if not isinstance(geometry, ArmGeometry):
            raise InvalidInput(f"geometry must be an ArmGeometry, got {type(geometry).__name__}")
        if held is not None and (not isinstance(held, Shape)
                                 or held.joint != geometry.robot.nq - 1):
            raise InvalidInput("held must be a Shape attached to the arm's last joint "
                               "(collision.geometry.attached_box)")
        self.geometry = geometry
        self.table = None if table is None else col.as_obstacle(table)
        self.target = None if target is None else col.as_box(target, "target")
        self.obstacles: Obstacles = as_obstacles(obstacles)
        self.held = held
        self.shapes: tuple[Shape, ...] = geometry.shapes + (() if held is None else (held,))
        self.table_margins = table_margins(geometry, _margin("table_margin", table_margin),
                                           _margin("arm_table_margin", arm_table_margin),
                                           len(self.shapes))
        self.object_margin = _margin("object_margin", object_margin)
        self.obstacle_margin = _margin("obstacle_margin", obstacle_margin)
        self.resolution = _margin("resolution", resolution)
        if self.resolution == 0:
            raise InvalidInput("resolution must be > 0 (m), got 0")
        if self_collision is not None and not isinstance(self_collision, SelfCollision):
            raise InvalidInput("self_collision must be a SelfCollision or None, got "
                               f"{type(self_collision).__name__}")
        self.self_collision = self_collision
        self.self_margin = _margin("self_margin", self_margin)
        self.reach = geometry.reach(self.shapes)
        self.lines = 0

    def poses(self, Q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Poses (N, S, 4, 4) of :attr:`shapes` (the held one last) for ``Q`` (N, nq)."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        if self.held is None:
            return self.geometry.poses(Q)
        J = self.geometry.joint_frames(Q)
        idx = np.array([s.joint for s in self.shapes])
        P = np.stack([s.placement for s in self.shapes])
        return J[:, idx] @ P

    def _violations(self, Q: NDArray[np.float64], first: bool) -> list[str]:
        """Messages of the margins broken at configurations ``Q``; only the first when
        ``first``."""
        out: list[str] = []
        poses = self.poses(Q)
        shapes, n_arm = self.shapes, len(self.geometry.shapes)
        if self.table is not None:
            slack, d, _, k = col.worst_clearance(self.table, shapes, poses, self.table_margins)
            if slack < 0.0:
                out.append(f"{shapes[k].name} is {d * 1e3:.1f} mm from the table "
                           f"(margin {self.table_margins[k] * 1e3:.1f} mm)")
                if first:
                    return out
        if self.target is not None:
            d, _, k = col.clearance(self.target, shapes[:n_arm], poses[:, :n_arm])
            if d < self.object_margin:
                out.append(f"{shapes[k].name} is {d * 1e3:.1f} mm from the object "
                           f"(margin {self.object_margin * 1e3:.1f} mm)")
                if first:
                    return out
        if len(self.obstacles):
            # only whether a shape is within the margin counts: pairs farther are not refined
            d, _, k, j = self.obstacles.clearance(shapes, poses, horizon=self.obstacle_margin)
            if d < self.obstacle_margin:
                out.append(f"{shapes[k].name} is {d * 1e3:.1f} mm from "
                           f"{self.obstacles.name(j)} (margin {self.obstacle_margin * 1e3:.1f} "
                           "mm)")
                if first:
                    return out
        if self.self_collision is not None:
            # the arm's shape poses are the first of this check's (not computed again)
            same = self.self_collision.arm is self.geometry
            ok = self.self_collision.clear(Q, self.self_margin,
                                           poses[:, :n_arm] if same else None)
            if not ok.all():
                i = int(np.flatnonzero(~ok)[0])
                out.append(self.self_collision.why(Q[i], self.self_margin))
        return out

    def clear(self, Q: NDArray[np.float64]) -> bool:
        """Whether every configuration of ``Q`` (N, nq) or (nq,) keeps every margin; checked
        in order, a few at a time, up to the first that does not."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        return all(not self._violations(Q[i:i + _BATCH], first=True)
                   for i in range(0, Q.shape[0], _BATCH))

    def line(self, qa: NDArray[np.float64], qb: NDArray[np.float64]) -> bool:
        """Whether the straight joint-space line from ``qa`` to ``qb`` (rad) keeps every
        margin (``qa`` itself is not checked)."""
        self.lines += 1
        n = max(int(math.ceil(float(np.abs(qb - qa) @ self.reach) / self.resolution)), 1)
        # the far end first, then coarse to fine: a blocked line fails in its first batches
        s = (np.arange(n, 0, -1)[_coarse_to_fine(n)] / n)[:, None]
        return self.clear(qa + s * (qb - qa))

    def why(self, q: NDArray[np.float64]) -> str:
        """Why configuration ``q`` (rad) is not clear, naming the shape and the obstacle
        ("" when it is)."""
        return "; ".join(self._violations(np.asarray(q, float)[None], first=False))
