"""Lower bounds of the self-collision pairs' distances as one generated C function.

For every checked pair of :class:`~optgrasp.collision.selfcollision.SelfCollision`
the bound is the larger of two: the centre distance minus both bounding radii, and
the distance of the smaller shape's centre to the larger solid (a box or a cylinder)
minus the smaller one's radius; a cylinder near a box is covered by
:data:`SPHERES` spheres along its axis. Both are lower bounds of the exact distance,
so coal needs to run only on pairs whose bound is below a cutoff. The fixed shapes'
poses are constants of the function (they do not move with the arm); the input is one
configuration's arm shape poses, row-major 4 x 4 each, base frame, metres.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from optgrasp.ik.compiled import compiled
from optgrasp.ik.mapped import MappedCall, map_rows

#: spheres along a cylinder's axis in the bound of its distance to a box
SPHERES = 4
#: configurations per mapped call beyond the first ones (calls of up to this many are of
#: exactly their size)
_CHUNK = 16


def _pose(X: ca.SX, fixed: NDArray[np.float64], n_arm: int, s: int):
    """(R (3 x 3), t (3,)) of shape ``s``: symbolic for an arm shape, constant otherwise."""
    if s < n_arm:
        e = [X[16 * s + k] for k in range(16)]
        R = ca.vertcat(*[ca.horzcat(*e[4 * r: 4 * r + 3]) for r in range(3)])
        return R, ca.vertcat(e[3], e[7], e[11])
    T = fixed[s - n_arm]
    return ca.DM(T[:3, :3]), ca.DM(T[:3, 3])


def _to_box(p, half) -> ca.SX:
    q = ca.fabs(p) - ca.DM(half)
    out = ca.fmax(q, 0.0)
    return ca.sqrt(ca.sumsqr(out)) + ca.fmin(ca.mmax(q), 0.0)


def _to_cylinder(p, radius: float, half_length: float) -> ca.SX:
    radial = ca.sqrt(p[0] ** 2 + p[1] ** 2) - radius
    axial = ca.fabs(p[2]) - half_length
    return ca.sqrt(ca.fmax(radial, 0.0) ** 2 + ca.fmax(axial, 0.0) ** 2) + \
        ca.fmin(ca.fmax(radial, axial), 0.0)


def _solid(kind: Sequence[str], radius, half, a: int, b: int) -> tuple[int, int] | None:
    """(solid, other) of a pair: the larger of its boxes and cylinders, or the only one;
    None when neither shape is a box or a cylinder."""
    solid_a, solid_b = kind[a] in ("box", "cylinder"), kind[b] in ("box", "cylinder")
    if not (solid_a or solid_b):
        return None
    a_near = solid_a and (radius[a] >= radius[b] or not solid_b)
    return (a, b) if a_near else (b, a)


def bound_function(kind: Sequence[str], radius, half, pairs_a, pairs_b,
                   fixed: NDArray[np.float64], n_arm: int) -> ca.Function:
    """The CasADi function ``P (16 n_arm,) -> bounds (pairs,)`` (m) for shapes of ``kind``
    ("box", "cylinder", ...), bounding ``radius`` and ``half`` sizes (box half sizes, else
    radius and half length), pairs ``pairs_a[k], pairs_b[k]`` of shape indices (arm
    shapes first, then the fixed ones at poses ``fixed`` (F, 4, 4))."""
    X = ca.SX.sym("P", 16 * n_arm)
    poses = [_pose(X, fixed, n_arm, s) for s in range(len(kind))]
    out = bound_expressions(poses, kind, radius, half, pairs_a, pairs_b)
    return ca.Function("self_bounds", [X], [out])


def bound_expressions(poses, kind: Sequence[str], radius, half, pairs_a, pairs_b) -> ca.SX:
    """The pairs' bounds (pairs,) as expressions of the shapes' ``poses``: one
    ``(R (3 x 3), t (3,))`` per shape, symbolic or constant (arguments as
    :func:`bound_function` takes them)."""
    out = []
    for a, b in zip(pairs_a, pairs_b, strict=True):
        gap = poses[a][1] - poses[b][1]
        bound = ca.norm_2(gap) - (radius[a] + radius[b])
        sb = _solid(kind, radius, half, int(a), int(b))
        if sb is not None:
            bound = ca.fmax(bound, _solid_bound(poses, kind, radius, half, *sb))
        out.append(bound)
    return ca.vertcat(*out)


def _solid_bound(poses, kind, radius, half, near: int, far: int) -> ca.SX:
    R, t = poses[near]
    Rf, tf = poses[far]
    if kind[near] == "cylinder":
        return _to_cylinder(R.T @ (tf - t), half[near][0], half[near][1]) - radius[far]
    if kind[far] != "cylinder":
        return _to_box(R.T @ (tf - t), half[near]) - radius[far]
    r, hl = half[far][0], half[far][1]
    ball = float(np.sqrt(r ** 2 + (hl / SPHERES) ** 2))
    ds = [_to_box(R.T @ (tf + hl * ((2.0 * i + 1.0) / SPHERES - 1.0) * Rf[:, 2] - t),
                  half[near]) for i in range(SPHERES)]
    return ca.mmin(ca.vertcat(*ds)) - ball


class PairBounds:
    """:func:`bound_function` compiled, evaluated on (n, n_arm, 4, 4) arm shape poses."""

    def __init__(self, fn: ca.Function, n_arm: int) -> None:
        self._fn, self._n_arm = compiled(fn, tag="self-bounds"), n_arm
        self._calls: dict[int, MappedCall] = {}

    def __call__(self, arm_poses: NDArray[np.float64]) -> NDArray[np.float64]:
        """Bounds (n, pairs) in m for arm shape poses (n, n_arm, 4, 4), base frame."""
        flat = arm_poses.reshape(len(arm_poses), 16 * self._n_arm)
        return map_rows(self._fn, self._calls, [flat], _CHUNK)[0]
