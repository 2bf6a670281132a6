"""What a grasp candidate's checks ask of its configurations, as one generated C function.

For a configuration ``q`` (rad) and a table plane it gives the tool pose, every arm
shape's signed clearance above the plane (as :func:`~optgrasp.collision.geometry.
plane_clearance`) and the lower bounds of the self-collision pairs (as
:mod:`optgrasp.collision.selfbounds`): the forward kinematics of
:class:`~optgrasp.collision.geometry.LinkFrames`, the arm's shapes posed on their joints,
all in C. Mapped over a few configurations it replaces a dozen numpy passes per grasp
candidate. Base frame, metres.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from optgrasp.collision.geometry import (
    ArmGeometry,
    arm_geometry,
    arm_geometry_unavailable,
    link_frames,
)
from optgrasp.collision.selfbounds import bound_expressions
from optgrasp.collision.selfcollision import (
    SelfCollision,
    self_collision,
    self_collision_unavailable,
)
from optgrasp.ik.compiled import compiled
from optgrasp.ik.mapped import MappedCall, map_rows

#: configurations per mapped call beyond the first ones
_CHUNK = 16


@dataclass(frozen=True, eq=False)
class Posture:
    """:class:`PostureKernel`'s answer for ``n`` configurations: ``tool`` (n, 4, 4) poses,
    ``clearance`` (n, S) of the arm's shapes above the plane (m) and ``bounds`` (n, pairs)
    of the self-collision pairs (m, lower bounds of the exact distances)."""

    tool: NDArray[np.float64]
    clearance: NDArray[np.float64]
    bounds: NDArray[np.float64]


def _shape_poses(robot, geom: ArmGeometry, q: ca.SX) -> tuple[ca.SX, list]:
    """The tool pose and every arm shape's pose (R, t) as expressions of ``q``."""
    lf = link_frames(robot)
    frames = []
    T = None
    for i in range(robot.nq):
        f, g = (ca.sin(q[i]), 1.0 - ca.cos(q[i])) if lf._revolute[i] else (q[i], 0.0)
        local = ca.DM(lf._A[i]) + f * ca.DM(lf._B[i]) + g * ca.DM(lf._C[i])
        T = local if T is None else T @ local
        frames.append(T)
    poses = []
    for s in geom.shapes:
        P = frames[s.joint] @ ca.DM(s.placement)
        poses.append((P[:3, :3], P[:3, 3]))
    return T @ ca.DM(lf._tip), poses


def _clearance(shape, R: ca.SX, t: ca.SX, plane: ca.SX) -> ca.SX:
    """Signed distance (m) of a shape at (R, t) above ``plane`` (normal, offset)."""
    n = plane[:3]
    proj = [ca.fabs(ca.dot(n, R[:, j])) for j in range(3)]
    if shape.kind == "box":
        reach = sum(p * float(h) for p, h in zip(proj, shape.half, strict=True))
    elif shape.kind == "cylinder":
        reach = shape.half[1] * proj[2] + shape.half[0] * ca.sqrt(ca.fmax(1.0 - proj[2] ** 2,
                                                                          0.0))
    elif shape.kind == "capsule":
        reach = shape.half[1] * proj[2] + shape.half[0]
    else:
        reach = shape.half[0]
    return ca.dot(n, t) + plane[3] - reach


def posture_function(robot, geom: ArmGeometry, sc: SelfCollision) -> ca.Function:
    """``(q (nq,), plane (4,)) -> (tool (16,) row-major, clearance (S,), bounds (pairs,))``."""
    q, plane = ca.SX.sym("q", robot.nq), ca.SX.sym("plane", 4)
    tool, arm = _shape_poses(robot, geom, q)
    fixed = [(ca.DM(T[:3, :3]), ca.DM(T[:3, 3])) for T in sc.fixed_poses]
    a, b = sc.pair_indices
    bounds = bound_expressions(arm + fixed, [s.kind for s in sc.shapes],
                               [s.radius for s in sc.shapes], [s.half for s in sc.shapes], a, b)
    clear = ca.vertcat(*[_clearance(s, R, t, plane)
                         for s, (R, t) in zip(geom.shapes, arm, strict=True)])
    return ca.Function(f"posture_{robot.nq}", [q, plane],
                       [ca.densify(v) for v in (ca.reshape(tool.T, 16, 1), clear, bounds)])


class PostureKernel:
    """:func:`posture_function` compiled, evaluated on configurations ``Q`` (n, nq)."""

    def __init__(self, robot) -> None:
        geom, sc = arm_geometry(robot), self_collision(robot)
        self._fn = compiled(posture_function(robot, geom, sc), tag=f"posture:{robot.name}")
        self._calls: dict[int, MappedCall] = {}

    def __call__(self, Q: NDArray[np.float64], normal: NDArray[np.float64],
                 offset: float) -> Posture:
        """The tool poses, the clearances above the plane ``normal . p + offset = 0`` and the
        self-collision bounds of ``Q`` (n, nq; rad)."""
        n = len(Q)
        plane = np.append(np.asarray(normal, float), float(offset))
        tool, clear, bounds = map_rows(self._fn, self._calls, [Q, plane], _CHUNK)
        return Posture(tool.reshape(n, 4, 4), clear, bounds)


_KERNELS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def posture_kernel(robot) -> PostureKernel | None:
    """The (cached) kernel of ``robot``; None when its arm has no primitive collision
    geometry or no self-collision check."""
    if robot not in _KERNELS:
        ok = arm_geometry_unavailable(robot) is None and \
            self_collision_unavailable(robot) is None
        _KERNELS[robot] = PostureKernel(robot) if ok else None
    return _KERNELS[robot]
