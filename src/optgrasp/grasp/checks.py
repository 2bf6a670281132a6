"""Independent geometric checks of a grasp against a known object box and table.

They use only the plan's poses and configurations, the robot's forward
kinematics and plain box geometry (a separating-axis test), none of the
planner's bounds, so a benchmark can judge any strategy with them. Frames:
every pose is 4x4 in the robot's base frame; the table is the plane
``normal . p + offset = 0`` (normal up). Metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from optgrasp.collision.geometry import (
    HalfSpace,
    arm_geometry,
    arm_geometry_unavailable,
    plane_clearance,
)
from optgrasp.grasp.gripper import Gripper
from optgrasp.poses import pose_errors


def boxes_intersect(c1, R1, h1, c2, R2, h2, eps: float = 1e-12) -> bool:
    """True when two oriented boxes (centres, rotation columns = axes, half sizes) overlap."""
    R = R1.T @ R2
    t = R1.T @ (np.asarray(c2, float) - np.asarray(c1, float))
    A = np.abs(R) + eps
    for i in range(3):
        if abs(t[i]) > h1[i] + A[i] @ h2:
            return False
    for j in range(3):
        if abs(t @ R[:, j]) > h1 @ A[:, j] + h2[j]:
            return False
    for i in range(3):
        for j in range(3):
            i1, i2 = (i + 1) % 3, (i + 2) % 3
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            ra = h1[i1] * A[i2, j] + h1[i2] * A[i1, j]
            rb = h2[j1] * A[i, j2] + h2[j2] * A[i, j1]
            if abs(t[i2] * R[i1, j] - t[i1] * R[i2, j]) > ra + rb:
                return False
    return True


def segment_hits_box(p0, p1, centre, R, half) -> bool:
    """True when the segment p0-p1 meets the oriented box (slab test)."""
    a = R.T @ (np.asarray(p0, float) - centre)
    d = R.T @ (np.asarray(p1, float) - np.asarray(p0, float))
    lo, hi = 0.0, 1.0
    for i in range(3):
        if abs(d[i]) < 1e-15:
            if abs(a[i]) > half[i]:
                return False
            continue
        t1, t2 = (-half[i] - a[i]) / d[i], (half[i] - a[i]) / d[i]
        lo, hi = max(lo, min(t1, t2)), min(hi, max(t1, t2))
        if lo > hi:
            return False
    return True


@dataclass(frozen=True)
class GraspCheck:
    """Outcome of :func:`check_grasp`: ``ok`` and the names of the failed checks."""

    ok: bool
    failed: tuple[str, ...]


#: height (m) of the default table top above the base (the synthetic scenes' and the
#: MuJoCo trial's table, inside the tabletop region of the design's workspace study)
DEFAULT_TABLE_HEIGHT = 0.75

CHECKS = ("planned", "fk", "limits", "fingers_clear", "palm_clear", "pregrasp_clear",
          "above_table", "contact", "arm_above_table")


def check_hand(G: NDArray, P: NDArray, box_pose: NDArray, box_size, gripper: Gripper,
               table_normal=(0.0, 0.0, 1.0), table_offset: float = -DEFAULT_TABLE_HEIGHT,
               shape: str = "box") -> list[str]:
    """Names of the failed geometric checks of the hand at the grasp pose ``G`` and the
    pre-grasp pose ``P`` (4x4, base frame) against the true box (see :func:`check_grasp`)."""
    G = np.asarray(G, float)
    c, Rb = box_pose[:3, 3], box_pose[:3, :3].copy()
    hb = np.asarray(box_size, float) / 2
    if shape == "cylinder":
        z = Rb[:, 2]
        a = G[:3, 2] - (G[:3, 2] @ z) * z
        if np.linalg.norm(a) < 1e-9:
            a = G[:3, 1] - (G[:3, 1] @ z) * z
        a /= np.linalg.norm(a)
        Rb = np.column_stack([a, np.cross(z, a), z])

    def hits(T, centre, half) -> bool:
        return boxes_intersect(T[:3, :3] @ centre + T[:3, 3], T[:3, :3], half, c, Rb, hb)

    failed = []
    if any(hits(G, fc, fh) for fc, fh in gripper.finger_boxes()):
        failed.append("fingers_clear")
    if hits(G, *gripper.palm_box()):
        failed.append("palm_clear")
    P = np.asarray(P, float)
    if any(hits(P, bc, bh) for bc, bh in [gripper.palm_box()] + gripper.finger_boxes()):
        failed.append("pregrasp_clear")
    n = np.asarray(table_normal, float)
    pts = gripper.hand_points() @ G[:3, :3].T + G[:3, 3]
    if float(np.min(pts @ n + table_offset)) < 0.0:
        failed.append("above_table")
    half_open = gripper.max_opening / 2
    if not segment_hits_box(G[:3, 3] - half_open * G[:3, 1], G[:3, 3] + half_open * G[:3, 1],
                            c, Rb, hb):
        failed.append("contact")
    return failed


def check_grasp(robot, plan, box_pose: NDArray, box_size, gripper: Gripper,
                table_normal=(0.0, 0.0, 1.0), table_offset: float = -DEFAULT_TABLE_HEIGHT,
                pose_tol: tuple[float, float] = (1e-3, 1e-2), shape: str = "box") -> GraspCheck:
    """Check ``plan`` (anything with ``success``, ``grasp_pose``, ``pregrasp_pose``, ``q``,
    ``q_pregrasp``, ``q_lift``) against the true object box ``box_pose`` (4x4 centre pose,
    base frame) of ``box_size`` (m) on the table plane.

    Checks: the open fingers and the palm do not intersect the box at the grasp and the
    hand does not at the pre-grasp; every hand corner is above the table; the fingers'
    closing segment through the grasp point meets the box; all configurations are within
    the joint limits and ``fk(q)`` is the grasp pose; no collision shape of the arm (the
    URDF's wrist servos, forearm...) dips below the table at the grasp, pre-grasp or lift.
    An upright cylinder (``shape`` "cylinder", ``box_size`` = (diameter, diameter, height))
    is checked as its bounding box turned to face the approach, which holds the cylinder
    whatever its yaw.
    """
    if not getattr(plan, "success", False) or plan.grasp_pose is None:
        return GraspCheck(False, ("planned",))
    failed = []
    G = np.asarray(plan.grasp_pose, float)
    pe, oe = pose_errors(robot.fk(plan.q), G)
    if pe > pose_tol[0] or oe > pose_tol[1]:
        failed.append("fk")
    if not all(robot.within_limits(q, tol=1e-9) for q in (plan.q, plan.q_pregrasp, plan.q_lift)):
        failed.append("limits")
    failed += check_hand(G, plan.pregrasp_pose, box_pose, box_size, gripper, table_normal,
                         table_offset, shape)
    if _arm_penetrates(robot, (plan.q, plan.q_pregrasp, plan.q_lift), table_normal,
                       table_offset):
        failed.append("arm_above_table")
    return GraspCheck(not failed, tuple(failed))


def _arm_penetrates(robot, configurations, table_normal, table_offset) -> bool:
    """Whether a collision shape of the arm (from its URDF) dips below the table plane at one
    of ``configurations``; False for robots without primitive collision geometry."""
    if arm_geometry_unavailable(robot):
        return False
    geom = arm_geometry(robot)
    plane = HalfSpace(np.asarray(table_normal, float), float(table_offset))
    return bool(plane_clearance(geom.shapes, geom.poses(np.array(configurations)), plane).min()
                < 0.0)
