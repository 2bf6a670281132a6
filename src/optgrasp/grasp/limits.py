"""The feasibility limits of a grasp, each one object that says why a grasp breaks it.

A limit looks at the grasp's three configurations (grasp, pre-grasp, lift; rad)
and answers with the reason it is broken, "" when it holds; :class:`GraspLimits`
composes them and answers with the first broken one, as the planner asks before
it keeps a candidate. Poses and distances in the robot's base frame, metres.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from optgrasp.collision.geometry import (
    FINGER_TABLE_MARGIN,
    HalfSpace,
    arm_geometry,
    arm_geometry_unavailable,
    table_margins,
    worst_clearance,
)
from optgrasp.collision.selfcollision import SELF_MARGIN, self_contact
from optgrasp.grasp.neighbours import NeighbourCheck
from optgrasp.grasp.target import GraspTarget


class GraspLimit(Protocol):
    """Anything that says why a grasp breaks it ("" when it holds). A limit whose
    ``takes_arm_poses`` is true also takes the keyword ``arm_poses`` (3, S, 4, 4): the
    poses of :func:`~optgrasp.collision.geometry.arm_geometry`'s shapes at the three
    configurations, which :class:`GraspLimits` computes once for all its limits."""

    def why(self, q: NDArray[np.float64], q_pre: NDArray[np.float64],
            q_lift: NDArray[np.float64]) -> str: ...


class TableLimit:
    """Every arm link keeps ``margin`` (m; the fingers the trajectory check's
    ``table_margin``) above the target's table plane; nothing is checked for a robot
    without primitive collision geometry."""

    takes_arm_poses = True

    def __init__(self, robot, target: GraspTarget, margin: float) -> None:
        self.geometry = None if arm_geometry_unavailable(robot) else arm_geometry(robot)
        self.plane = HalfSpace(target.table_normal, target.table_offset)
        self.margins = None if self.geometry is None else \
            table_margins(self.geometry, FINGER_TABLE_MARGIN, margin)

    def why(self, q, q_pre, q_lift, arm_poses=None) -> str:
        if self.geometry is None:
            return ""
        geom = self.geometry
        if arm_poses is None:
            arm_poses = geom.poses(np.array((q, q_pre, q_lift)))
        slack, d, k, j = worst_clearance(self.plane, geom.shapes, arm_poses, self.margins)
        if slack >= 0.0:
            return ""
        pose = ("grasp", "pre-grasp", "lift")[k]
        return (f"collides with the table: {geom.shapes[j].name} is {d * 1e3:.1f} mm "
                f"from it at the {pose} (margin {self.margins[j] * 1e3:.1f} mm)")


class SelfLimit:
    """The arm keeps ``margin`` (m) from the robot's own links (torso, head, other arm)."""

    takes_arm_poses = True

    def __init__(self, robot, margin: float = SELF_MARGIN) -> None:
        self.robot, self.margin = robot, float(margin)

    def why(self, q, q_pre, q_lift, arm_poses=None) -> str:
        why = self_contact(self.robot, (q, q_pre, q_lift), self.margin, arm_poses)
        return f"the arm would touch the robot itself: {why}" if why else ""


class GraspLimits:
    """The limits a candidate must keep, asked in order: the table, the other objects
    (:class:`~optgrasp.grasp.neighbours.NeighbourCheck`), the robot's own body."""

    def __init__(self, table: TableLimit, neighbours: NeighbourCheck,
                 others: Sequence[GraspLimit] = ()) -> None:
        self.table, self.neighbours = table, neighbours
        self.items: tuple[GraspLimit, ...] = (table, neighbours, *others)

    def why(self, q, q_pre, q_lift, joint_frames: NDArray[np.float64] | None = None) -> str:
        """The first broken limit's reason, "" when every one holds (the arm is posed once
        for all of them, from ``joint_frames`` (3, nq, 4, 4) of the three configurations,
        :func:`~optgrasp.collision.geometry.link_frames`' ``joints``, when given)."""
        geom = self.table.geometry
        poses = None
        if geom is not None:
            poses = (geom.poses(np.array((q, q_pre, q_lift))) if joint_frames is None
                     else geom.poses_of(joint_frames))
        for limit in self.items:
            why = (limit.why(q, q_pre, q_lift, arm_poses=poses)
                   if getattr(limit, "takes_arm_poses", False) else limit.why(q, q_pre, q_lift))
            if why:
                return why
        return ""
