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
    link_frames,
    table_margins,
    worst_clearance,
)
from optgrasp.collision.posture import Posture, posture_kernel
from optgrasp.collision.selfcollision import SELF_MARGIN, self_collision_unavailable, self_contact
from optgrasp.grasp.neighbours import NeighbourCheck
from optgrasp.grasp.target import GraspTarget


class GraspLimit(Protocol):
    """Anything that says why a grasp breaks it ("" when it holds). A limit whose
    ``takes_evaluation`` is true also takes the keyword ``evaluation``: the three
    configurations posed once for all the limits (:class:`Evaluation`)."""

    def why(self, q: NDArray[np.float64], q_pre: NDArray[np.float64],
            q_lift: NDArray[np.float64]) -> str: ...


class Evaluation:
    """The configurations ``Q`` (k, nq; rad) of ``robot`` posed once: the tool poses
    ``tool`` (k, 4, 4; base frame), the :class:`~optgrasp.collision.posture.Posture` of
    ``plane`` when the robot has a posture kernel (else None), and the poses of the arm's
    collision shapes on demand."""

    def __init__(self, robot, Q: NDArray[np.float64], plane: HalfSpace | None = None) -> None:
        self.robot, self.Q, self.plane = robot, Q, plane
        kernel = posture_kernel(robot) if plane is not None else None
        self.posture: Posture | None = None
        self._frames = self._arm_poses = None
        if kernel is not None:
            self.posture = kernel(Q, plane.normal, plane.offset)
            self.tool = self.posture.tool
        else:
            kin = link_frames(robot)
            self._frames = kin.joints(Q)
            self.tool = kin.tool_of(self._frames)

    def arm_poses(self) -> NDArray[np.float64]:
        """Poses (k, S, 4, 4) of :func:`~optgrasp.collision.geometry.arm_geometry`'s shapes."""
        if self._arm_poses is None:
            frames = link_frames(self.robot).joints(self.Q) if self._frames is None \
                else self._frames
            self._arm_poses = arm_geometry(self.robot).poses_of(frames)
        return self._arm_poses


class TableLimit:
    """Every arm link keeps ``margin`` (m; the fingers the trajectory check's
    ``table_margin``) above the target's table plane; nothing is checked for a robot
    without primitive collision geometry."""

    takes_evaluation = True

    def __init__(self, robot, target: GraspTarget, margin: float) -> None:
        self.robot = robot
        self.geometry = None if arm_geometry_unavailable(robot) else arm_geometry(robot)
        self.plane = HalfSpace(target.table_normal, target.table_offset)
        self.margins = None if self.geometry is None else \
            table_margins(self.geometry, FINGER_TABLE_MARGIN, margin)

    def why(self, q, q_pre, q_lift, evaluation: Evaluation | None = None) -> str:
        if self.geometry is None:
            return ""
        geom = self.geometry
        if evaluation is None or evaluation.robot is not self.robot:
            evaluation = Evaluation(self.robot, np.array((q, q_pre, q_lift)))
        post = evaluation.posture
        if post is not None and evaluation.plane is self.plane:
            slack_all = post.clearance - self.margins
            k, j = np.unravel_index(int(np.argmin(slack_all)), slack_all.shape)
            slack, d = float(slack_all[k, j]), float(post.clearance[k, j])
        else:
            slack, d, k, j = worst_clearance(self.plane, geom.shapes, evaluation.arm_poses(),
                                             self.margins)
        if slack >= 0.0:
            return ""
        pose = ("grasp", "pre-grasp", "lift")[k]
        return (f"collides with the table: {geom.shapes[j].name} is {d * 1e3:.1f} mm "
                f"from it at the {pose} (margin {self.margins[j] * 1e3:.1f} mm)")


class SelfLimit:
    """The arm keeps ``margin`` (m) from the robot's own links (torso, head, other arm)."""

    takes_evaluation = True

    def __init__(self, robot, margin: float = SELF_MARGIN) -> None:
        self.robot, self.margin = robot, float(margin)

    def why(self, q, q_pre, q_lift, evaluation: Evaluation | None = None) -> str:
        if self_collision_unavailable(self.robot) is not None:
            return ""
        own = evaluation is not None and evaluation.robot is self.robot
        post = evaluation.posture if own else None
        # every pair's lower bound clear of the margin: no exact distance can be closer
        if post is not None and (post.bounds.size == 0 or post.bounds.min() >= self.margin):
            return ""
        why = self_contact(self.robot, (q, q_pre, q_lift), self.margin,
                           evaluation.arm_poses() if own else None)
        return f"the arm would touch the robot itself: {why}" if why else ""


class GraspLimits:
    """The limits a candidate must keep, asked in order: the table, the other objects
    (:class:`~optgrasp.grasp.neighbours.NeighbourCheck`), the robot's own body."""

    def __init__(self, table: TableLimit, neighbours: NeighbourCheck,
                 others: Sequence[GraspLimit] = ()) -> None:
        self.table, self.neighbours = table, neighbours
        self.items: tuple[GraspLimit, ...] = (table, neighbours, *others)

    def evaluate(self, q, q_pre, q_lift) -> Evaluation:
        """The three configurations posed once for :meth:`why` and the candidate's poses."""
        plane = self.table.plane if self.table.geometry is not None else None
        return Evaluation(self.table.robot, np.array((q, q_pre, q_lift)), plane)

    def why(self, q, q_pre, q_lift, evaluation: Evaluation | None = None) -> str:
        """The first broken limit's reason, "" when every one holds (the configurations
        posed once for all of them: ``evaluation``, :meth:`evaluate`'s, when given)."""
        if evaluation is None:
            evaluation = self.evaluate(q, q_pre, q_lift)
        for limit in self.items:
            why = (limit.why(q, q_pre, q_lift, evaluation=evaluation)
                   if getattr(limit, "takes_evaluation", False) else limit.why(q, q_pre, q_lift))
            if why:
                return why
        return ""
