"""An oracle for "a grasp exists" that shares nothing with the grasp planner.

It uses only the robot's URDF (forward kinematics through ``optgrasp.robot``, the
collision primitives read straight from the file), the gripper's physical
description (thesis facts, section 2) and the true object box. None of the
planner's families, bounds, margins, finger boxes, IK solvers or collision code.

* Hand (in the wrist frame ``right_arm_link7``: z along the last axis = approach,
  y = closing): finger pivots at y = +-0.045 m, z = 0.085 m; fingers 0.09 m long,
  0.02 (x) by 0.012 (y) m; the gap at the pivots is 0.078 m and the open
  fingertips' inner faces 0.10 m apart, so each open finger is turned outward by
  atan(0.011 / 0.09) = 7.0 deg (the tapered opening). Grip centre at z = 0.130 m,
  tool point (the IK target of ``right_tool``) at z = 0.165 m.
* Sampler (around the true box, deterministic): a closing axis along one of the
  box's axes whose width leaves ``FINGER_CLEARANCE`` on each side of the open
  fingers, an approach along one of the other two axes (either sign; not from
  below), then rolls about the approach, tilts about the closing axis, offsets
  along the remaining axis and depths (the object's near face between 0.095 and
  0.160 m from the wrist, i.e. inside the finger span). A coarse level first
  (no roll, tilt or offset), then the fine grid; the search stops at the first
  grasp that passes every check.
* IK: TRAC-IK (``pytracik``, Speed, 4 ms) from three seeds at the grasp; the
  pre-grasp (the hand backed off ``PREGRASP_BACKOFF`` along the approach) and the
  lift (``LIFT`` up) from the grasp solution. The candidates and seeds are the same
  on every run; TRAC-IK itself is time-bounded with two racing solvers, so the joint
  values it returns, and for a candidate at the edge of reach whether it returns
  one, can differ between runs.
* Checks (:meth:`Oracle.check_configurations`, also used to grade any plan):
  joint limits; with coal signed distances, every collision primitive of the
  arm and the hand (URDF) and the open fingers at least ``TABLE_CLEARANCE`` above
  the table at all three configurations and at least ``OBJECT_CLEARANCE`` from the
  object at the grasp and the pre-grasp (the fingers ``FINGER_CLEARANCE``); the
  region between the fingers (z 0.105-0.170 m) meets the object at the grasp. The
  three configurations are checked, not the motions between them.
"""

from __future__ import annotations

import itertools
import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import coal
import numpy as np
import pytracik
from scipy.spatial.transform import Rotation

from optgrasp.robot import Robot

WRIST = "right_arm_link7"
ARM_LINKS = tuple(f"right_arm_link{i}" for i in range(1, 8))
PIVOT_Y, PIVOT_Z = 0.045, 0.085
FINGER_LENGTH, FINGER_WIDTH, FINGER_THICKNESS = 0.09, 0.02, 0.012
PIVOT_GAP, OPEN_GAP = 0.078, 0.10
GRIP_Z, TOOL_Z = 0.130, 0.165
FINGER_CLEARANCE = 0.001     # m, each side of the object inside the open fingers
OBJECT_CLEARANCE = 0.001     # m, the rest of the hand and the arm from the object
TABLE_CLEARANCE = 0.002      # m, every part above the table
PREGRASP_BACKOFF = 0.10      # m along the approach
LIFT = 0.08                  # m straight up
GRIP_REGION = (0.105, 0.170)  # z range (wrist frame) that must meet the object
NEAR_FACE_COARSE = (0.11, 0.145)
NEAR_FACE_FINE = (0.095, 0.125, 0.145, 0.16)
ROLLS = np.radians((0.0, -20.0, 20.0))
TILTS = np.radians((0.0, -10.0, 10.0, -25.0, 25.0))
MAX_APPROACH_UP = 0.2        # approach z component above this = from below: skipped


def _tf(T: np.ndarray) -> coal.Transform3s:
    return coal.Transform3s(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))


def _rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _pose(R: np.ndarray, p) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def _origin(el) -> np.ndarray:
    o = el.find("origin")
    xyz = [0.0, 0.0, 0.0] if o is None else [float(v) for v in o.get("xyz", "0 0 0").split()]
    rpy = [0.0, 0.0, 0.0] if o is None else [float(v) for v in o.get("rpy", "0 0 0").split()]
    return _pose(Rotation.from_euler("xyz", rpy).as_matrix(), xyz)


def urdf_collision_shapes(urdf_text: str, links) -> list[tuple[str, object, np.ndarray]]:
    """(link, coal shape, pose in the link frame) of every box / cylinder / sphere collision
    element of ``links``; raises ValueError on another geometry (meshes are not read)."""
    root = ET.fromstring(urdf_text)
    out = []
    for link in root.iter("link"):
        if link.get("name") not in links:
            continue
        for col in link.iter("collision"):
            g = col.find("geometry")[0]
            if g.tag == "box":
                shape = coal.Box(*[float(v) for v in g.get("size").split()])
            elif g.tag == "cylinder":
                shape = coal.Cylinder(float(g.get("radius")), float(g.get("length")))
            elif g.tag == "sphere":
                shape = coal.Sphere(float(g.get("radius")))
            else:
                raise ValueError(f"link {link.get('name')}: collision geometry {g.tag!r} "
                                 "is not a box, cylinder or sphere")
            out.append((link.get("name"), shape, _origin(col)))
    return out


def open_fingers() -> list[tuple[coal.Box, np.ndarray]]:
    """The two open fingers as (box, pose in the wrist frame), each turned about its pivot so
    that the inner faces are PIVOT_GAP apart at the pivots and OPEN_GAP at the tips."""
    inner_pivot = PIVOT_GAP / 2
    turn = math.atan2(OPEN_GAP / 2 - inner_pivot, FINGER_LENGTH)
    out = []
    for side in (1.0, -1.0):
        R = _rot_x(-side * turn)                   # tip moves outward, away from y = 0
        centre = np.array([0.0, side * PIVOT_Y, PIVOT_Z]) + R @ [0.0, 0.0, FINGER_LENGTH / 2]
        out.append((coal.Box(FINGER_WIDTH, FINGER_THICKNESS, FINGER_LENGTH), _pose(R, centre)))
    return out


@dataclass(frozen=True)
class OracleResult:
    """Whether a grasp was found, its configurations (grasp, pre-grasp, lift) and the number
    of candidate poses that reached the IK."""

    found: bool
    q: tuple | None
    ik_calls: int
    candidates: int


class Oracle:
    """The referee: sampler, TRAC-IK and coal checks of Justina's right arm (see module doc)."""

    def __init__(self, robot: Robot, timeout: float = 0.004, seeds: int = 3, seed: int = 0):
        text = robot.urdf.read_text()
        self.robot = robot
        self.shapes = urdf_collision_shapes(text, ARM_LINKS)
        self.fingers = open_fingers()
        self.grip = (coal.Box(FINGER_WIDTH, PIVOT_GAP, GRIP_REGION[1] - GRIP_REGION[0]),
                     _pose(np.eye(3), [0.0, 0.0, sum(GRIP_REGION) / 2]))
        self.table = None
        saved, null = [os.dup(1), os.dup(2)], os.open(os.devnull, os.O_WRONLY)
        try:                                   # KDL warns about the root link's inertia
            os.dup2(null, 1)
            os.dup2(null, 2)
            self.ik = pytracik.TRAC_IK("base_link", "right_tool", text, timeout, 1e-5,
                                       pytracik.SolveType.Speed)
        finally:
            for fd, saved_fd in zip((1, 2), saved, strict=True):
                os.dup2(saved_fd, fd)
                os.close(saved_fd)
            os.close(null)
        pytracik.set_joint_limits(self.ik, list(robot.lower), list(robot.upper))
        rng = np.random.default_rng(seed)
        self.seeds = [robot.mid] + list(robot.random_q(seeds - 1, rng))
        self.shoulder = robot.frame_pose("right_arm_link2", robot.mid)[:3, 3]
        self.reach = 0.065 + 0.275 + 0.226 + 0.02   # shoulder offset + upper arm + forearm

    # -- geometry -------------------------------------------------------------------------
    @staticmethod
    def _dist(s1, T1, s2, T2) -> float:
        res = coal.DistanceResult()
        return float(coal.distance(s1, _tf(T1), s2, _tf(T2), coal.DistanceRequest(), res))

    def _hand_parts(self, W: np.ndarray):
        """(shape, world pose, is_finger) of the wrist link's primitives and the open fingers
        for the wrist pose ``W``."""
        parts = [(s, W @ P, False) for link, s, P in self.shapes if link == WRIST]
        return parts + [(s, W @ P, True) for s, P in self.fingers]

    def _hand_clear(self, W, obj, table_z: float) -> bool:
        """Open hand at wrist pose ``W`` clear of the object and the table (no IK needed)."""
        shape, T = obj
        for s, P, finger in self._hand_parts(W):
            if self._dist(s, P, shape, T) < (FINGER_CLEARANCE if finger else OBJECT_CLEARANCE):
                return False
            if self._table_dist(s, P, table_z) < TABLE_CLEARANCE:
                return False
        return True

    def _table_dist(self, s, P, table_z: float) -> float:
        plane = coal.Halfspace(np.array([0.0, 0.0, 1.0]), table_z)
        return self._dist(s, P, plane, np.eye(4))

    def _arm_parts(self, q):
        poses = {link: self.robot.frame_pose(link, q) for link in ARM_LINKS}
        parts = [(s, poses[link] @ P, False) for link, s, P in self.shapes]
        return parts + [(s, poses[WRIST] @ P, True) for s, P in self.fingers]

    def check_configurations(self, q, q_pre, q_lift, obj, table_z: float) -> list[str]:
        """Names of the failed checks of a grasp at ``q`` with its pre-grasp ``q_pre`` and
        lift ``q_lift`` (rad); ``obj`` = (coal shape, 4x4 world pose) of the true object."""
        failed = []
        qs = [np.asarray(v, float) for v in (q, q_pre, q_lift)]
        if not all(self.robot.within_limits(v, tol=1e-9) for v in qs):
            failed.append("limits")
        shape, T = obj
        for name, v in zip(("grasp", "pregrasp", "lift"), qs, strict=True):
            parts = self._arm_parts(v)
            if min(self._table_dist(s, P, table_z) for s, P, _ in parts) < TABLE_CLEARANCE:
                failed.append(f"table_{name}")
            if name == "lift":
                continue
            if any(self._dist(s, P, shape, T) < (FINGER_CLEARANCE if f else OBJECT_CLEARANCE)
                   for s, P, f in parts):
                failed.append(f"object_{name}")
        W = self.robot.frame_pose(WRIST, qs[0])
        g, P = self.grip
        if self._dist(g, W @ P, shape, T) > 0.0:
            failed.append("not_between_fingers")
        return failed

    # -- sampler --------------------------------------------------------------------------
    def wrist_poses(self, box_pose: np.ndarray, size, fine: bool):
        """Candidate wrist poses (4x4, base frame) around the box ``box_pose`` of ``size``."""
        R, c = box_pose[:3, :3], box_pose[:3, 3]
        size = np.asarray(size, float)
        fit = OPEN_GAP - 2.0 * FINGER_CLEARANCE
        for k in range(3):
            if size[k] > fit:
                continue
            for j in (m for m in range(3) if m != k):
                f = 3 - k - j
                for sign in (1.0, -1.0):
                    a0 = sign * R[:, j]
                    if a0[2] > MAX_APPROACH_UP:
                        continue
                    rolls, tilts = (ROLLS, TILTS) if fine else ((0.0,), (0.0,))
                    off = min(0.04, size[f] / 4)
                    offsets = (0.0, -off, off) if fine else (0.0,)
                    faces = NEAR_FACE_FINE if fine else NEAR_FACE_COARSE
                    for roll, tilt, o, face in itertools.product(rolls, tilts, offsets, faces):
                        yield self._wrist(R[:, k], a0, R[:, f], c, size[j], roll, tilt, o, face)

    @staticmethod
    def _wrist(closing, approach, free, centre, depth, roll, tilt, offset, near_face):
        """Wrist pose: approach tilted by ``tilt`` about the closing axis, then the hand rolled
        by ``roll`` about the approach; the object's centre ``near_face + depth / 2`` ahead of
        the wrist along the approach, shifted ``offset`` along ``free``."""
        rt = Rotation.from_rotvec(tilt * closing).as_matrix()
        z = rt @ approach
        rr = Rotation.from_rotvec(roll * z).as_matrix()
        y = rr @ closing
        x = np.cross(y, z)
        p = centre + offset * free - (near_face + depth / 2) * z
        return _pose(np.column_stack([x, y, z]), p)

    # -- search ---------------------------------------------------------------------------
    def _solve(self, T_tool: np.ndarray, seeds) -> np.ndarray | None:
        quat = Rotation.from_matrix(T_tool[:3, :3]).as_quat()   # x, y, z, w
        for s in seeds:
            out = pytracik.ik(self.ik, list(s), *T_tool[:3, 3], *quat)
            if out[0] >= 0:
                return np.asarray(out[1:], float)
        return None

    def search(self, box_pose: np.ndarray, size, shape: str, table_z: float) -> OracleResult:
        """First grasp of the coarse, then the fine sampling that passes every check."""
        obj = object_shape(box_pose, size, shape)
        tool = _pose(np.eye(3), [0.0, 0.0, TOOL_Z])
        ik_calls = n = 0
        seen = set()
        for fine in (False, True):
            for W in self.wrist_poses(box_pose, size, fine):
                key = tuple(np.round(W[:3, :].ravel(), 6))
                if key in seen:
                    continue
                seen.add(key)
                n += 1
                if np.linalg.norm(W[:3, 3] - self.shoulder) > self.reach:
                    continue
                if not self._hand_clear(W, obj, table_z):
                    continue
                ik_calls += 1
                q = self._solve(W @ tool, self.seeds)
                if q is None:
                    continue
                P = W.copy()
                P[:3, 3] -= PREGRASP_BACKOFF * W[:3, 2]
                L = W.copy()
                L[2, 3] += LIFT
                q_pre, q_lift = self._solve(P @ tool, [q]), self._solve(L @ tool, [q])
                if q_pre is None or q_lift is None:
                    continue
                if not self.check_configurations(q, q_pre, q_lift, obj, table_z):
                    return OracleResult(True, (q, q_pre, q_lift), ik_calls, n)
        return OracleResult(False, None, ik_calls, n)


def object_shape(box_pose: np.ndarray, size, shape: str):
    """(coal shape, 4x4 pose) of the true object: a box, or an upright cylinder of
    ``size`` = (diameter, diameter, height)."""
    size = np.asarray(size, float)
    if shape == "cylinder":
        return coal.Cylinder(size[0] / 2, size[2]), np.asarray(box_pose, float)
    return coal.Box(*size), np.asarray(box_pose, float)
