"""Clearance of the arm's links to the table and to the target object.

The arm's collision primitives (boxes and cylinders of the URDF, read through
pinocchio) are posed for many configurations at once with a vectorised
forward kinematics. Distances to a table plane (a half-space: everything with
``normal . p + offset < 0`` is table) are analytic; distances to a box (the
object, or a table given as a box) come from coal, evaluated only where a
cheap bound (centre-to-box distance minus the shape's bounding radius) says
the exact minimum could be. Everything is in the robot's base frame, metres;
a negative clearance is a penetration depth.
"""

from __future__ import annotations

import functools
import math
import weakref
from dataclasses import dataclass
from typing import Any

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from optgrasp.chain import PRISMATIC, SerialChain
from optgrasp.errors import InvalidInput
from optgrasp.poses import check_pose
from optgrasp.robot import Robot


@dataclass(frozen=True, eq=False)
class HalfSpace:
    """A table plane ``normal . p + offset = 0`` (unit normal pointing up, base frame);
    the obstacle is the side where ``normal . p + offset < 0``."""

    normal: NDArray[np.float64]
    offset: float


@dataclass(frozen=True, eq=False)
class BoxObstacle:
    """A box: pose ``frame`` (4x4, base frame, origin at the centre) and full ``extents`` (m)."""

    frame: NDArray[np.float64]
    extents: NDArray[np.float64]

    @property
    def half(self) -> NDArray[np.float64]:
        return 0.5 * self.extents


Obstacle = HalfSpace | BoxObstacle

#: smallest clearances (m) the checks accept by default: the fingers to the table, the other
#: arm links to the table (a link brushing the table top drags it), any shape to an object;
#: chosen above the simulated contact tolerance (a few mm), not measured on the robot
FINGER_TABLE_MARGIN = 0.003
ARM_TABLE_MARGIN = 0.01
OBJECT_MARGIN = 0.01


def as_plane(plane: Any, name: str = "table") -> HalfSpace:
    """A :class:`HalfSpace` from an object with ``.normal`` and ``.offset`` or a
    ``(normal, offset)`` tuple; the normal must be a unit vector."""
    if isinstance(plane, HalfSpace):
        return plane
    if hasattr(plane, "normal") and hasattr(plane, "offset"):
        normal, offset = plane.normal, plane.offset
    elif isinstance(plane, (tuple, list)) and len(plane) == 2:
        normal, offset = plane
    else:
        raise InvalidInput(f"{name} must have .normal and .offset or be a (normal, offset) "
                           f"tuple, got {type(plane).__name__}")
    n = np.asarray(normal, dtype=float)
    if n.shape != (3,) or not np.all(np.isfinite(n)) or abs(np.linalg.norm(n) - 1.0) > 1e-6:
        raise InvalidInput(f"{name} normal must be a finite unit 3-vector, got {normal!r}")
    if not np.isfinite(float(offset)):
        raise InvalidInput(f"{name} offset must be finite, got {offset!r}")
    return HalfSpace(n, float(offset))


def as_box(box: Any, name: str = "object") -> BoxObstacle:
    """A :class:`BoxObstacle` from an object with ``.frame`` and ``.extents`` or a
    ``(frame, extents)`` tuple (4x4 rigid pose in the base frame, 3 sizes > 0 m)."""
    if isinstance(box, BoxObstacle):
        return box
    if hasattr(box, "frame") and hasattr(box, "extents"):
        frame, extents = box.frame, box.extents
    elif isinstance(box, (tuple, list)) and len(box) == 2:
        frame, extents = box
    else:
        raise InvalidInput(f"{name} must have .frame and .extents or be a (frame, extents) "
                           f"tuple, got {type(box).__name__}")
    T = check_pose(frame, f"{name} frame", tol=1e-6)
    e = np.asarray(extents, dtype=float)
    if e.shape != (3,) or not np.all(np.isfinite(e)) or not np.all(e > 0):
        raise InvalidInput(f"{name} extents must be three sizes > 0 (m), got {extents!r}")
    return BoxObstacle(T.copy(), e.copy())


def as_obstacle(table: Any) -> Obstacle:
    """The table as a half-space (``.normal``/``.offset`` or ``(normal, offset)``) or as a box
    (``.frame``/``.extents`` or ``(4x4 frame, extents)``)."""
    if isinstance(table, (HalfSpace, BoxObstacle)):
        return table
    if hasattr(table, "frame") and hasattr(table, "extents"):
        return as_box(table, "table")
    if isinstance(table, (tuple, list)) and len(table) == 2 and np.shape(table[0]) == (4, 4):
        return as_box(table, "table")
    return as_plane(table, "table")


class LinkFrames:
    """Vectorised forward kinematics of a :class:`~optgrasp.chain.SerialChain`, the frame
    of every joint after its motion, with the per-joint factors computed once.

    Joint ``i`` moves its frame by ``P_i J_i(q) = A_i + f(q) B_i + g(q) C_i`` (``P_i``
    its fixed placement): for a revolute joint ``f, g = sin q, 1 - cos q`` and
    ``B_i, C_i = P_i K, P_i K^2`` (Rodrigues, ``K`` the axis' cross-product matrix);
    for a prismatic one ``f = q`` and ``B_i`` the placement's move along the axis.
    """

    def __init__(self, chain: SerialChain) -> None:
        self.chain, n = chain, chain.n
        self._A = np.asarray(chain.placements[:n], float).copy()
        self._B, self._C = np.zeros((n, 4, 4)), np.zeros((n, 4, 4))
        self._revolute = np.array([k != PRISMATIC for k in chain.kinds])
        for i in range(n):
            a = chain.axes[i]
            K = np.zeros((4, 4))
            if self._revolute[i]:
                K[:3, :3] = [[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]]
                self._C[i] = self._A[i] @ K @ K
            else:
                K[:3, 3] = a
            self._B[i] = self._A[i] @ K
        self._tip = np.asarray(chain.placements[n], float)

    def joints(self, Q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Frames of every joint after its motion for ``Q`` (N, nq): (N, nq, 4, 4)."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        f = np.where(self._revolute, np.sin(Q), Q)
        g = np.where(self._revolute, 1.0 - np.cos(Q), 0.0)
        local = (self._A[None] + f[..., None, None] * self._B[None]
                 + g[..., None, None] * self._C[None])            # (N, nq, 4, 4)
        out = np.empty_like(local)
        T = local[:, 0]
        out[:, 0] = T
        for i in range(1, local.shape[1]):
            T = out[:, i] = T @ local[:, i]
        return out

    def tool(self, Q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Tool poses (N, 4, 4) of ``Q`` (N, nq): the chain's forward kinematics."""
        return self.tool_of(self.joints(Q))

    def tool_of(self, joints: NDArray[np.float64]) -> NDArray[np.float64]:
        """Tool poses (N, 4, 4) from the joint frames (N, nq, 4, 4) of :meth:`joints`."""
        return joints[:, -1] @ self._tip


_LINK_FRAMES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def link_frames(robot: Robot) -> LinkFrames:
    """The (cached) :class:`LinkFrames` of ``robot``'s arm chain."""
    lf = _LINK_FRAMES.get(robot)
    if lf is None:
        lf = _LINK_FRAMES[robot] = LinkFrames(robot.chain)
    return lf


@dataclass(frozen=True, eq=False)
class Shape:
    """One collision primitive rigidly attached to joint ``joint`` (0-based) of the arm."""

    name: str
    link: str
    joint: int
    placement: NDArray[np.float64]  # in the joint's frame
    kind: str  # "box" | "cylinder" | "sphere" | "capsule"
    half: NDArray[np.float64]  # box half sizes; else (radius, half length, 0)
    radius: float  # bounding-sphere radius about the shape's centre
    geometry: Any  # the coal shape


class ArmGeometry:
    """Collision primitives of the links moved by the arm's joints (fingers included)."""

    def __init__(self, robot: Robot, finger_key: str = "finger") -> None:
        self.robot = robot
        full = robot.full_model
        geom = pin.buildGeomFromUrdf(full, str(robot.urdf), pin.COLLISION)
        shapes = []
        for go in geom.geometryObjects:
            frame = full.frames[go.parentFrame]
            if not robot.model.existFrame(frame.name):
                continue
            red = robot.model.frames[robot.model.getFrameId(frame.name)]
            if red.parentJoint == 0:
                continue  # fixed to the base: cannot change its clearance
            placement = (red.placement * frame.placement.inverse() * go.placement).homogeneous
            shapes.append(_shape(go, frame.name, red.parentJoint - 1, placement))
        if not shapes:
            raise InvalidInput(f"{robot.name} has no collision geometry on its moving links")
        self.shapes: tuple[Shape, ...] = tuple(shapes)
        self.is_finger = np.array([finger_key in s.link for s in shapes])
        self._chain = robot.chain
        self._frames = link_frames(robot)
        self._joint_of = np.array([s.joint for s in self.shapes])
        self._placements = np.stack([s.placement for s in self.shapes])

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.shapes)

    def joint_frames(self, Q: ArrayLike) -> NDArray[np.float64]:
        """Frames of every joint (after its motion) for ``Q`` (N, nq): (N, nq, 4, 4)."""
        return self._frames.joints(Q)

    def reach(self, shapes: tuple[Shape, ...] | None = None) -> NDArray[np.float64]:
        """Upper bound (m) of the distance from each joint's origin to any point of the
        ``shapes`` it moves (nq,): a point moves at most ``sum_j |dq_j| reach_j`` when the
        joints move monotonically by ``dq``."""
        shapes = self.shapes if shapes is None else shapes
        c = self._chain
        link = np.array([np.linalg.norm(c.placements[m][:3, 3]) for m in range(1, c.n)])
        # along[j, k]: path length of the chain from joint j's origin to joint k's
        along = np.zeros((c.n, c.n))
        for j in range(c.n):
            along[j, j + 1:] = np.cumsum(link[j:])
        out = np.zeros(c.n)
        for s in shapes:
            extent = np.linalg.norm(s.placement[:3, 3]) + s.radius
            for j in range(s.joint + 1):
                out[j] = max(out[j], along[j, s.joint] + extent)
        return out

    def poses(self, Q: ArrayLike) -> NDArray[np.float64]:
        """Poses of every shape for ``Q`` (N, nq): (N, S, 4, 4) in the base frame."""
        return self.poses_of(self.joint_frames(Q))

    def poses_of(self, joints: NDArray[np.float64]) -> NDArray[np.float64]:
        """:meth:`poses` from the joint frames (N, nq, 4, 4) of :meth:`joint_frames`."""
        return joints[:, self._joint_of] @ self._placements


def _shape(go: Any, link: str, joint: int, placement: NDArray[np.float64]) -> Shape:
    g = go.geometry
    if isinstance(g, coal.Box):
        half = np.asarray(g.halfSide, dtype=float).copy()
        return Shape(go.name, link, joint, placement, "box", half, float(np.linalg.norm(half)), g)
    if isinstance(g, (coal.Cylinder, coal.Capsule)):
        r, hl = float(g.radius), float(g.halfLength)
        kind = "cylinder" if isinstance(g, coal.Cylinder) else "capsule"
        bound = float(np.hypot(r, hl)) if kind == "cylinder" else r + hl
        return Shape(go.name, link, joint, placement, kind, np.array([r, hl, 0.0]), bound, g)
    if isinstance(g, coal.Sphere):
        r = float(g.radius)
        return Shape(go.name, link, joint, placement, "sphere", np.array([r, 0.0, 0.0]), r, g)
    raise InvalidInput(f"collision geometry {go.name!r} is a {type(g).__name__}; only boxes, "
                       "cylinders, capsules and spheres are supported")


def plane_clearance(shapes: tuple[Shape, ...], poses: NDArray[np.float64],
                    plane: HalfSpace) -> NDArray[np.float64]:
    """Signed distance (m) of every shape at every pose (N, S, 4, 4) above ``plane``: (N, S)."""
    n = plane.normal
    R, c = poses[..., :3, :3], poses[..., :3, 3]
    height = c @ n + plane.offset
    proj = np.abs(np.einsum("nsij,i->nsj", R, n))  # |n . axis_j| per shape axis
    box, half, radius, axial, side = _plane_terms(shapes)
    # a box reaches sum_j |n . axis_j| half_j below its centre; a cylinder hl |n . z| +
    # r sin(angle), a capsule hl |n . z| + r, a sphere r
    sin = np.sqrt(np.clip(1.0 - proj[..., 2] ** 2, 0.0, 1.0))
    round_reach = axial * proj[..., 2] + radius * np.where(side, sin, 1.0)
    reach = np.where(box, np.einsum("nsj,sj->ns", proj, half), round_reach)
    return height - reach


@functools.lru_cache(maxsize=32)
def _plane_terms(shapes: tuple[Shape, ...]) -> tuple[NDArray[np.float64], ...]:
    """Per shape, for :func:`plane_clearance`: whether it is a box, its box half sizes (or
    zeros), the radius and axial half length of a round shape, and whether the radius
    acts sideways only (a cylinder; a capsule's or a sphere's acts in every direction)."""
    box = np.array([s.kind == "box" for s in shapes])
    half = np.array([s.half if s.kind == "box" else np.zeros(3) for s in shapes]).reshape(-1, 3)
    radius = np.array([0.0 if s.kind == "box" else s.half[0] for s in shapes])
    axial = np.array([s.half[1] if s.kind in ("cylinder", "capsule") else 0.0 for s in shapes])
    side = np.array([s.kind == "cylinder" for s in shapes])
    return box, half, radius, axial, side


def box_point_distance(box: BoxObstacle, points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Signed distance (m) of ``points`` (..., 3) to ``box`` (negative inside)."""
    local = (points - box.frame[:3, 3]) @ box.frame[:3, :3]
    q = np.abs(local) - box.half
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    return outside + np.minimum(q.max(axis=-1), 0.0)


def box_clearance(shapes: tuple[Shape, ...], poses: NDArray[np.float64], box: BoxObstacle,
                  mask: NDArray[np.bool_] | None = None) -> tuple[float, int, int]:
    """Exact smallest signed distance (m) of the shapes selected by ``mask`` (S,) over all
    poses (N, S, 4, 4) to ``box``, with the (pose index, shape index) where it occurs;
    ``(inf, -1, -1)`` when no shape is selected."""
    sel = np.arange(len(shapes)) if mask is None else np.flatnonzero(mask)
    if sel.size == 0 or poses.shape[0] == 0:
        return float("inf"), -1, -1
    radius = np.array([shapes[k].radius for k in sel])
    bound = box_point_distance(box, poses[:, sel][..., :3, 3]) - radius  # (N, len(sel))
    order = np.argsort(bound, axis=None)
    best, where = float("inf"), (-1, -1)
    obstacle = coal.Box(*box.extents)
    T_box = coal.Transform3s(box.frame[:3, :3], box.frame[:3, 3])
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    req.enable_signed_distance = True
    for flat in order:
        i, j = divmod(int(flat), sel.size)
        if bound[i, j] >= best:
            break
        k = sel[j]
        T = poses[i, k]
        res.clear()
        d = coal.distance(shapes[k].geometry, coal.Transform3s(T[:3, :3], T[:3, 3]),
                          obstacle, T_box, req, res)
        if d < best:
            best, where = float(d), (i, int(k))
    return best, where[0], where[1]


def attached_box(geometry: ArmGeometry, box: BoxObstacle, q: ArrayLike,
                 name: str = "carried_object") -> Shape:
    """``box`` as a shape rigidly attached to the arm's last joint at configuration ``q``
    (the object held by the gripper after the grasp)."""
    J = geometry.joint_frames(q)[0, -1]
    placement = np.linalg.inv(J) @ box.frame
    half = box.half.copy()
    return Shape(name, name, geometry._chain.n - 1, placement, "box", half,
                 float(np.linalg.norm(half)), coal.Box(*box.extents))


def grown(box: BoxObstacle, pad: float) -> BoxObstacle:
    """``box`` grown by ``pad`` (m, >= 0) on every side, about the same frame."""
    if not (math.isfinite(pad) and pad >= 0.0):
        raise InvalidInput(f"pad must be a finite length >= 0 (m), got {pad!r}")
    return BoxObstacle(np.asarray(box.frame, float), np.asarray(box.extents, float) + 2.0 * pad)


def clearance(obstacle: Obstacle, shapes: tuple[Shape, ...], poses: NDArray[np.float64],
              mask: NDArray[np.bool_] | None = None) -> tuple[float, int, int]:
    """Smallest signed distance (m) of the selected shapes over the poses (N, S, 4, 4) to
    ``obstacle``, with (pose index, shape index); ``(inf, -1, -1)`` if nothing selected."""
    if isinstance(obstacle, BoxObstacle):
        return box_clearance(shapes, poses, obstacle, mask)
    sel = np.arange(len(shapes)) if mask is None else np.flatnonzero(mask)
    if sel.size == 0 or poses.shape[0] == 0:
        return float("inf"), -1, -1
    d = plane_clearance(tuple(shapes[k] for k in sel), poses[:, sel], obstacle)
    i, j = np.unravel_index(int(np.argmin(d)), d.shape)
    return float(d[i, j]), int(i), int(sel[j])


def clearance_by_margin(obstacle: Obstacle, shapes: tuple[Shape, ...],
                        poses: NDArray[np.float64], margins: NDArray[np.float64]
                        ) -> list[tuple[float, float, int, int]]:
    """:func:`clearance` of each group of shapes that share a margin (m, one per shape):
    ``(margin, clearance, pose index, shape index)`` per group that has shapes."""
    margins = np.asarray(margins, dtype=float)
    out = []
    for m in np.unique(margins):
        d, i, k = clearance(obstacle, shapes, poses, margins == m)
        if k >= 0:
            out.append((float(m), d, i, k))
    return out


def worst_clearance(obstacle: Obstacle, shapes: tuple[Shape, ...], poses: NDArray[np.float64],
                    margins: NDArray[np.float64]) -> tuple[float, float, int, int]:
    """The shape that comes nearest to its own margin (m, one per shape) over the poses
    (N, S, 4, 4): ``(clearance - margin, clearance, pose index, shape index)``;
    ``(inf, inf, -1, -1)`` if there are no shapes."""
    if isinstance(obstacle, HalfSpace) and shapes and poses.shape[0]:
        # a plane's clearances are analytic: every shape at once
        d = plane_clearance(tuple(shapes), poses, obstacle)
        slack = d - np.asarray(margins, dtype=float)
        i, k = np.unravel_index(int(np.argmin(slack)), slack.shape)
        return float(slack[i, k]), float(d[i, k]), int(i), int(k)
    groups = clearance_by_margin(obstacle, shapes, poses, margins)
    if not groups:
        return float("inf"), float("inf"), -1, -1
    m, d, i, k = min(groups, key=lambda g: g[1] - g[0])
    return d - m, d, i, k


_GEOMETRY: weakref.WeakKeyDictionary[Robot, ArmGeometry] = weakref.WeakKeyDictionary()


def arm_geometry(robot: Robot) -> ArmGeometry:
    """The collision primitives of ``robot``'s arm, built once per robot."""
    geom = _GEOMETRY.get(robot)
    if geom is None:
        geom = _GEOMETRY[robot] = ArmGeometry(robot)
    return geom


def table_margins(geometry: ArmGeometry, finger_margin: float, arm_margin: float,
                  n_shapes: int | None = None) -> NDArray[np.float64]:
    """Table margin (m) of each shape: ``finger_margin`` for the fingers and for shapes
    past the arm's own (a carried object), ``arm_margin`` for the other links."""
    n = len(geometry.shapes) if n_shapes is None else n_shapes
    out = np.full(n, float(finger_margin))
    out[:len(geometry.shapes)][~geometry.is_finger] = arm_margin
    return out


#: robots whose collision geometry cannot be built, with the reason
_NO_ARM_GEOMETRY: weakref.WeakKeyDictionary[Robot, str] = weakref.WeakKeyDictionary()


def arm_geometry_unavailable(robot: Robot) -> str | None:
    """Why ``robot``'s arm has no usable collision primitives (e.g. mesh-only collision
    geometry), or None when :func:`arm_geometry` works for it."""
    if robot not in _NO_ARM_GEOMETRY:
        try:
            arm_geometry(robot)
            return None
        except (InvalidInput, ValueError, RuntimeError) as exc:
            _NO_ARM_GEOMETRY[robot] = " ".join(str(exc).split())
    return _NO_ARM_GEOMETRY[robot]
