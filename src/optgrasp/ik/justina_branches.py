"""The closed-form IK branches of Justina's arm, written once for numpy and CasADi.

For one value of the redundancy parameter ``q1`` and the branch signs of
``q4``, ``q3`` and ``q6``, :func:`branch` gives the 7 joint angles (rad) that
place the tool at ``T_dh`` (tool pose in DH frame 0 of the right arm) and a
flag saying whether that branch exists (wrist centre in reach). Derivation, DH
frames of ``optgrasp.dh.JUSTINA_ARM``:

* shoulder point ``S1 = a (c1, s1, 0)``; in frame 1 the wrist centre is
  ``p = (c1 wx + s1 wy - a, wz, s1 wx - c1 wy)``;
* ``|p|^2 = L1^2 + L2^2 + 2 L1 L2 cos q4``; ``p_z = -L2 cos q3 sin q4``;
  ``(p_x, p_y)`` is ``(L1 + L2 c4, L2 s3 s4)`` rotated by ``q2``;
* ``R04^T R_target = Rz(q5) Ry(q6) Rz(q7)`` (Z-Y-Z angles), with columns of
  ``R04`` in closed form from those of ``R02``.
The branch function takes an array namespace (numpy here; any namespace with
the same few functions, e.g. CasADi's, works) and broadcasts over ``q1`` and
the branch signs, so one call evaluates every sample and branch.
"""

from __future__ import annotations

import math

import numpy as np

from optgrasp import dh
from optgrasp.ik import fastmath

A = dh.JUSTINA_ARM.rows[0].a          # shoulder offset (m)
L1 = dh.JUSTINA_ARM.rows[2].d         # upper arm (m)
L2 = dh.JUSTINA_ARM.rows[4].d         # forearm (m)
L3 = dh.JUSTINA_ARM.rows[6].d         # wrist centre to tool (m)
_EPS = 1e-12


class NumpyOps:
    """The array functions :func:`branches` needs, from numpy."""

    cos, sin, acos, atan2, sqrt, fabs = (np.cos, np.sin, np.arccos, np.arctan2, np.sqrt,
                                         np.abs)
    where = staticmethod(np.where)

    @staticmethod
    def clip(x, lo, hi):
        return np.minimum(np.maximum(x, lo), hi)


def _dot(u, v):
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def branches(xp, R, w, q1, s4sign, s3sign):
    """Joint angles of the two wrist branches of one arm branch, and its existence flag.

    ``R`` is the target rotation as rows ``R[i][j]``, ``w`` the wrist centre
    (DH frame 0, m), ``q1`` the redundancy parameter (rad), ``s4sign`` and
    ``s3sign`` (+-1) choose the signs of ``q4`` and ``q3``. Inputs may be numpy
    arrays (broadcast together) or CasADi scalars. Returns
    ``((q1, ..., q7) for wrist sign +1, (q1, ..., q7) for -1, exists)``.
    """
    c1, s1 = xp.cos(q1), xp.sin(q1)
    zero = 0.0 * q1
    px = c1 * w[0] + s1 * w[1] - A
    py = w[2] + zero
    pz = s1 * w[0] - c1 * w[1]
    c4raw = (px * px + py * py + pz * pz - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)
    ok4 = xp.fabs(c4raw) <= 1.0 + _EPS
    c4 = xp.clip(c4raw, -1.0, 1.0)
    s4 = s4sign * xp.sqrt(1.0 - c4 * c4)
    q4 = s4sign * xp.acos(c4)
    tiny = xp.fabs(s4) < _EPS
    c3raw = xp.where(tiny, 1.0, -pz / xp.where(tiny, 1.0, L2 * s4))
    ok3 = (xp.fabs(c3raw) <= 1.0 + _EPS) * ((1 - tiny) + tiny * (xp.fabs(pz) < _EPS))
    c3 = xp.clip(c3raw, -1.0, 1.0)
    s3 = s3sign * xp.sqrt(1.0 - c3 * c3)
    q3 = s3sign * xp.acos(c3)
    # q2 = atan2(py, px) - atan2(m, n), as one atan2 of the rotated vector
    m, n = L2 * s3 * s4, L1 + L2 * c4
    ys, xs = py * n - px * m, px * n + py * m
    q2 = xp.atan2(ys, xs)
    r2 = xp.sqrt(xs * xs + ys * ys)
    r2 = xp.where(r2 > 0.0, r2, 1.0)
    c2, s2 = xs / r2, ys / r2
    x2 = (-s2 * c1, -s2 * s1, c2)
    y2 = (s1, -c1, zero)
    z2 = (c2 * c1, c2 * s1, s2)
    a, b, c = s3 * c4, -c3 * c4, -s4
    x4 = tuple(a * x2[i] + b * y2[i] + c * z2[i] for i in range(3))
    y4 = tuple(c3 * x2[i] + s3 * y2[i] for i in range(3))
    a, b = s3 * s4, -c3 * s4
    z4 = tuple(a * x2[i] + b * y2[i] + c4 * z2[i] for i in range(3))
    col = [(R[0][j], R[1][j], R[2][j]) for j in range(3)]
    m02, m12, m22 = _dot(x4, col[2]), _dot(y4, col[2]), _dot(z4, col[2])
    m20, m21 = _dot(z4, col[0]), _dot(z4, col[1])
    m00, m10 = _dot(x4, col[0]), _dot(y4, col[0])
    sb = xp.sqrt(m02 * m02 + m12 * m12)
    sing = (sb < _EPS) * (m22 > 0.0)
    half = 0.5 * xp.atan2(m10, m00)
    q6 = xp.atan2(sb, m22)
    q5 = xp.atan2(m12, m02)
    q7 = xp.atan2(m21, -m20)
    # second wrist branch: (q5 + pi, -q6, q7 + pi), wrapped
    q5b = xp.where(q5 > 0.0, q5 - math.pi, q5 + math.pi)
    q7b = xp.where(q7 > 0.0, q7 - math.pi, q7 + math.pi)
    arm = (q1, q2, q3, q4)
    first = arm + (xp.where(sing, half, q5), xp.where(sing, zero, q6), xp.where(sing, half, q7))
    second = arm + (xp.where(sing, half, q5b), xp.where(sing, zero, -q6),
                    xp.where(sing, half, q7b))
    return first, second, ok4 * ok3


def wrist_centre(T_dh):
    """Wrist centre (origin of DH frame 5) of a tool pose in DH frame 0 (m)."""
    return T_dh[:3, 3] - L3 * T_dh[:3, 2]


_S4 = np.array([1.0, -1.0])[:, None, None]
_S3 = np.array([1.0, -1.0])[None, :, None]


def all_branches_np(T_dh: np.ndarray, q1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All 8 branches for each ``q1``: ``Q (8, N, 7)`` (rad) and existence mask ``(8, N)``.

    Branch ``k`` has wrist sign ``k // 4``, q4 sign ``(k // 2) % 2`` and q3 sign
    ``k % 2`` (0: positive, 1: negative).
    """
    q1 = np.atleast_1d(np.asarray(q1, dtype=float))
    first, second, ok = branches(NumpyOps, T_dh[:3, :3], wrist_centre(T_dh), q1, _S4, _S3)
    shape = (2, 2, q1.size)
    Q = np.empty((2,) + shape + (7,))
    for k, qs in enumerate((first, second)):
        for i, qi in enumerate(qs):
            Q[k, ..., i] = qi
    okb = np.broadcast_to(np.asarray(ok, dtype=bool), shape)
    return Q.reshape(8, q1.size, 7), np.broadcast_to(okb, (2,) + shape).reshape(8, q1.size)


class CasadiOps:
    """The array functions :func:`branches` needs, from CasADi (SX scalars)."""

    def __init__(self) -> None:
        import casadi as ca
        self.cos, self.sin, self.acos, self.atan2 = ca.cos, ca.sin, ca.acos, ca.atan2
        self.sqrt, self.fabs, self.where = ca.sqrt, ca.fabs, ca.if_else
        self._ca = ca

    def clip(self, x, lo, hi):
        return fastmath.fmin(fastmath.fmax(x, lo), hi)


class FastCasadiOps(CasadiOps):
    """:class:`CasadiOps` with the polynomial ``atan2``, ``acos``, ``sin`` and ``cos`` of
    :mod:`optgrasp.ik.fastmath` (error below 1e-11): for ranking candidates only."""

    def __init__(self) -> None:
        super().__init__()
        self.atan2, self.acos = fastmath.atan2, fastmath.acos
        self.sin, self.cos = fastmath.sin, fastmath.cos


def scored_branches_function(n: int):
    """CasADi function over ``n`` samples of ``q1``: ``(T[3x4], q1[1xn], lo, hi, w, r) ->
    (Q[7 x 8n], viol[1 x 8n], cost[1 x 8n])``, sample-major blocks of the 8 branches in the
    order of :func:`all_branches_np`. ``viol`` sums the limit violations (rad; 1e6 for a
    branch that does not exist), ``cost`` is ``sum_i w_i |q_i - r_i|``."""
    import casadi as ca
    ops = CasadiOps()
    T, q1 = ca.SX.sym("T", 3, 4), ca.SX.sym("q1")
    lo, hi, wt, ref = (ca.SX.sym(name, 7) for name in ("lo", "hi", "w", "r"))
    R = [[T[i, j] for j in range(3)] for i in range(3)]
    w = [T[i, 3] - L3 * T[i, 2] for i in range(3)]
    parts = [branches(ops, R, w, q1, s4, s3) for s4 in (1.0, -1.0) for s3 in (1.0, -1.0)]
    cols, viols, costs = [], [], []
    for wrist in (0, 1):
        for part in parts:
            qv = ca.vertcat(*part[wrist])
            v = ca.sum1(fastmath.fmax(lo - qv, 0.0) + fastmath.fmax(qv - hi, 0.0))
            cols.append(qv)
            viols.append(ca.if_else(part[2], v, 1e6))
            costs.append(ca.sum1(wt * ca.fabs(qv - ref)))
    outs = ca.cse([ca.horzcat(*cols), ca.horzcat(*viols), ca.horzcat(*costs)])
    one = ca.Function("justina_branches", [T, q1, lo, hi, wt, ref], outs)
    return one.map(n, [True, False, True, True, True, True], [False, False, False], {})
