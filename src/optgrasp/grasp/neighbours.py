"""Whether a grasp keeps its distance from the other objects: the hand and the arm against
the scene's obstacles (:mod:`optgrasp.collision.obstacles`).

The open fingers and the palm of the :class:`~optgrasp.grasp.gripper.Gripper`
and the arm's collision shapes are checked on the joint-space line from the
pre-grasp to the grasp configuration (the path of the approach segment, a
rest-to-rest motion), the arm's shapes also at the lift configuration (the
motion check samples the lift and the later segments). The line is sampled so
that no point of the hand (or of an arm shape) moves more than ``step`` m
between two samples; half of the largest motion between two samples is added
to the margin, so the check is never optimistic between samples either. Poses
in the robot's base frame, metres, joint values in rad.
"""

from __future__ import annotations

import math
import weakref

import numpy as np
from numpy.typing import NDArray

from optgrasp.collision.geometry import arm_geometry, arm_geometry_unavailable, link_frames
from optgrasp.collision.obstacles import Obstacles
from optgrasp.grasp.gripper import Gripper

#: names of the hand's boxes in reports, in the order of :func:`hand_boxes`
HAND_BOXES = ("palm", "open finger", "open finger")


def hand_boxes(gripper: Gripper) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Poses in the tool frame (3, 4, 4) and full extents (3, 3) (m) of the palm and the
    two fingers open at the gripper's maximum opening."""
    frames = np.tile(np.eye(4), (3, 1, 1))
    extents = np.empty((3, 3))
    for k, (centre, half) in enumerate([gripper.palm_box()] + gripper.finger_boxes()):
        frames[k, :3, 3] = centre
        extents[k] = 2.0 * half
    return frames, extents


def tool_reach(robot, extent: float) -> NDArray[np.float64]:
    """Upper bound (m) of the distance from each joint's origin to any point within
    ``extent`` m of the tool point (nq,): the chain's link lengths up to the tool."""
    c = robot.chain
    link = np.array([np.linalg.norm(P[:3, 3]) for P in c.placements[1:]])
    return np.array([link[j:].sum() for j in range(c.n)]) + extent


def _line(qa: NDArray[np.float64], qb: NDArray[np.float64], reach: NDArray[np.float64],
          step: float) -> tuple[NDArray[np.float64], float]:
    """Configurations from ``qa`` to ``qb`` (both included) no point moves more than ``step``
    between, and half the largest such motion (m)."""
    motion = float(np.abs(qb - qa) @ reach)
    n = max(1, math.ceil(motion / step))
    s = np.linspace(0.0, 1.0, n + 1)[:, None]
    return qa + s * (qb - qa), 0.5 * motion / n


def _where(i: int, n: int, ends: tuple[str, str], between: str) -> str:
    if i == 0:
        return f"at the {ends[0]}"
    if i == n - 1:
        return f"at the {ends[1]}"
    return f"on the {between} ({100.0 * i / (n - 1):.0f} % of the way)"


_FIXED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _fixed_parts(robot, gripper: Gripper) -> tuple:
    """What a check of ``robot`` and ``gripper`` needs whatever the obstacles: the hand's
    boxes (frames, extents), the hand's reach, the arm geometry (or None) and its reach;
    computed once per robot and gripper (read-only arrays)."""
    per_robot = _FIXED.setdefault(robot, {})
    parts = per_robot.get(gripper)
    if parts is None:
        frames, extents = hand_boxes(gripper)
        extent = float(np.max(np.linalg.norm(gripper.hand_points(), axis=1)))
        hand_reach = tool_reach(robot, extent)
        geometry = None if arm_geometry_unavailable(robot) else arm_geometry(robot)
        arm_reach = None if geometry is None else geometry.reach()
        for a in (frames, extents, hand_reach, arm_reach):
            if a is not None:
                a.flags.writeable = False
        parts = per_robot[gripper] = (frames, extents, hand_reach, geometry, arm_reach)
    return parts


class NeighbourCheck:
    """The grasp's clearance to ``obstacles`` (base frame): hand boxes of ``gripper`` and
    the arm's shapes (when the robot has primitive collision geometry) keep ``margin`` (m)."""

    def __init__(self, robot, gripper: Gripper, obstacles: Obstacles, margin: float,
                 step: float) -> None:
        self.robot, self.obstacles = robot, obstacles
        self.margin, self.step = float(margin), float(step)
        (self.frames, self.extents, self.hand_reach, self.geometry,
         self.arm_reach) = _fixed_parts(robot, gripper)
        self.fk = link_frames(robot).tool

    def why(self, q: NDArray[np.float64], q_pre: NDArray[np.float64],
            q_lift: NDArray[np.float64]) -> str:
        """Why the grasp at ``q`` (pre-grasp ``q_pre``, lift ``q_lift``) comes too near an
        obstacle, naming it; "" when it keeps the margin."""
        if not len(self.obstacles):
            return ""
        Q, dip = _line(q_pre, q, self.hand_reach, self.step)
        T = self.fk(Q)
        frames = (T[:, None] @ self.frames[None]).reshape(-1, 4, 4)
        # only whether the margin holds counts: farther pairs are not refined (horizon)
        D, J = self.obstacles.box_clearances(frames, np.tile(self.extents, (len(Q), 1)),
                                             horizon=self.margin + dip)
        k = int(np.argmin(D))
        if D[k] < self.margin + dip:
            i, b = divmod(k, len(HAND_BOXES))
            return self._message(J[k], HAND_BOXES[b], D[k], dip,
                                 _where(i, len(Q), ("pre-grasp", "grasp"), "approach"))
        if self.geometry is None:
            return ""
        shapes = self.geometry.shapes
        Q, dip = _line(q_pre, q, self.arm_reach, self.step)
        Q = np.vstack([Q, q_lift])
        d, i, s, j = self.obstacles.clearance(shapes, self.geometry.poses(Q),
                                              horizon=self.margin + dip)
        if d < self.margin + dip:
            where = "at the lift" if i == len(Q) - 1 else _where(i, len(Q) - 1, (
                "pre-grasp", "grasp"), "approach")
            return self._message(j, shapes[s].name, d, dip, where)
        return ""

    def _message(self, j: int, what: str, d: float, dip: float, where: str) -> str:
        return (f"blocked by {self.obstacles.name(int(j))}: the {what} is {d * 1e3:.1f} mm "
                f"from it {where} (margin {self.margin * 1e3:.1f} mm + {dip * 1e3:.1f} mm "
                "between samples)")
