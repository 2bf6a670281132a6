"""One grasp NLP: joint angles of grasp, pre-grasp and lift plus the grasp parameters.

Variables ``x = (q, q_pre, q_lift, psi, alpha, s/0.1, h/0.1)`` (rad, and
decimetres so that every variable has a similar scale; :class:`Layout` names
the parts, :data:`PARAMS` those of the residual's parameter vector). Constraints

    fk(q) = G(theta),  fk(q_pre) = G(theta) Tz(-backoff),  fk(q_lift) = Tup(lift) G(theta)
    lower <= x <= upper

with ``G`` the family's grasp pose of :mod:`optgrasp.grasp.candidates` and
the family's other constraints already folded into the bounds of ``theta``.
The 18 pose residuals and their Jacobian are one CasADi SX function (the
symbolic FK of :mod:`optgrasp.ik.symbolic`), generated as C and cached on
disk (:mod:`optgrasp.ik.compiled`); the object and family enter as
parameters, so the function is built once per robot. The iteration is a
sequential quadratic programme: each step is the QP of the cost's local
quadratic model, the linearised poses and the box (:mod:`optgrasp.grasp.sqp_step`;
DAQP by default), shortened to a trust region.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from optgrasp.grasp.layout import LENGTH_SCALE, Layout
from optgrasp.grasp.sqp_step import StepQP, make_step
from optgrasp.ik.compiled import compiled
from optgrasp.ik.symbolic import fk_sx

_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


class _ParamLayout:
    """Where each named part of the residual's parameter vector ``p`` lives."""

    object_rotation = slice(0, 9)     # column-major 3x3
    object_position = slice(9, 12)
    family_rotation = slice(12, 21)   # column-major 3x3
    post_rotation = slice(21, 30)     # column-major 3x3
    backoff = 30
    lift = 31
    size = 32


PARAMS = _ParamLayout()


def _rot_z_sx(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def _rot_y_sx(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))


def _pose_residual(T, R, t):
    """Position error (m) and 0.5 vee(E - E^T), E = R^T R_T (sin of the angle times the axis)."""
    E = ca.mtimes(R.T, T[:3, :3])
    eo = 0.5 * ca.vertcat(E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1])
    return ca.vertcat(T[:3, 3] - t, eo)


def build_residual(chain, name: str) -> ca.Function:
    """``(x, p) -> (e (18), J (18 x len(x)))`` for a chain of ``n`` joints."""
    L, P = Layout(chain.n), PARAMS
    x = ca.SX.sym("x", L.size)
    p = ca.SX.sym("p", P.size)
    O_R, O_t = ca.reshape(p[P.object_rotation], 3, 3), p[P.object_position]
    Rf = ca.reshape(p[P.family_rotation], 3, 3)
    Rpost = ca.reshape(p[P.post_rotation], 3, 3)
    backoff, lift = p[P.backoff], p[P.lift]
    psi, alpha = x[L.psi], x[L.alpha]
    s, h = LENGTH_SCALE * x[L.s], LENGTH_SCALE * x[L.h]
    Rz = _rot_z_sx(psi)
    R = ca.mtimes(O_R, ca.mtimes(Rz, ca.mtimes(Rf, ca.mtimes(_rot_y_sx(alpha), Rpost))))
    t = ca.mtimes(O_R, Rz[:, 0] * s + ca.vertcat(0, 0, h)) + O_t
    targets = ((R, t), (R, t - backoff * R[:, 2]), (R, t + lift * O_R[:, 2]))
    e = ca.vertcat(*[_pose_residual(fk_sx(chain, x[sl]), Rk, tk)
                     for sl, (Rk, tk) in zip((L.q, L.q_pre, L.q_lift), targets, strict=True)])
    return ca.Function(name, [x, p], [e, ca.jacobian(e, x)], ["x", "p"], ["e", "J"])


class Residual:
    """Fast calls of the residual function through CasADi's buffer interface.

    ``__call__(x, p)`` returns ``(e, J)`` as numpy arrays owned by this object
    (overwritten by the next call).
    """

    def __init__(self, fn: ca.Function) -> None:
        self.fn = fn
        n_x, n_e = fn.size1_in(0), fn.size1_out(0)
        sp = fn.sparsity_out(1)
        self._rows, self._cols = (np.asarray(v, dtype=np.intp) for v in sp.get_triplet())
        self._x, self._p = np.zeros(n_x), np.zeros(fn.size1_in(1))
        self.e, self._nz = np.zeros(n_e), np.zeros(sp.nnz())
        self.J = np.zeros((n_e, n_x))
        self._buf, self._run = fn.buffer()
        self._buf.set_arg(0, memoryview(self._x))
        self._buf.set_arg(1, memoryview(self._p))
        self._buf.set_res(0, memoryview(self.e))
        self._buf.set_res(1, memoryview(self._nz))

    def __call__(self, x: NDArray, p: NDArray) -> tuple[NDArray, NDArray]:
        self._x[:] = x
        self._p[:] = p
        self._run()
        self.J[self._rows, self._cols] = self._nz
        return self.e, self.J


def residual_function(robot, compile: bool = True) -> Residual:
    """The (cached) residual function of ``robot``: compiled C, or CasADi's VM."""
    cache = _CACHE.setdefault(robot, {})
    fn = cache.get(compile)
    if fn is None:
        f = build_residual(robot.chain, f"grasp_nlp_{robot.nq}")
        fn = Residual(compiled(f, tag=f"grasp:{robot.name}") if compile else f)
        cache[compile] = fn
    return fn


def pack_params(object_frame: NDArray, R_family: NDArray, R_post: NDArray, backoff: float,
                lift: float) -> NDArray[np.float64]:
    """The parameter vector of the residual function (layout :data:`PARAMS`)."""
    P = PARAMS
    p = np.empty(P.size)
    p[P.object_rotation] = np.asarray(object_frame)[:3, :3].ravel(order="F")
    p[P.object_position] = np.asarray(object_frame)[:3, 3]
    p[P.family_rotation] = np.asarray(R_family).ravel(order="F")
    p[P.post_rotation] = np.asarray(R_post).ravel(order="F")
    p[P.backoff], p[P.lift] = backoff, lift
    return p


@dataclass(frozen=True)
class SqpResult:
    """The last iterate ``x``, its residual norm (max |e|), iterations and convergence flag."""

    x: NDArray[np.float64]
    residual: float
    iterations: int
    converged: bool


def solve(fn: Residual, p: NDArray, x0: NDArray, lower: NDArray, upper: NDArray,
          cost, n: int, max_iter: int = 30, trust: float = 0.5,
          damping: float = 1e-3, tol: float = 2e-6, step_tol: float = 2e-3,
          give_up: tuple[int, float] = (12, 0.02), qp: str = "daqp") -> SqpResult:
    """SQP from ``x0`` (see the module docstring) on the objective ``cost`` (a
    :class:`~optgrasp.grasp.objective.CostModel`: its ``model(x, n)`` gives the gradient and
    Hessian model); ``qp`` names the inner-QP solver (:data:`optgrasp.grasp.sqp_step.STEPS`).

    Stops when a step is below ``step_tol``, or when the pose residual is still above
    ``give_up[1]`` (m or rad) after ``give_up[0]`` iterations; then a few pure
    constraint steps polish the poses to ``tol``.
    """
    x = np.clip(np.asarray(x0, dtype=float), lower, upper)
    m = x.size
    step = make_step(qp, m, fn.e.size)
    e = None
    it = 0
    for it in range(1, max_iter + 1):
        e, J = fn(x, p)
        g, H = cost.model(x, n)
        dx = step(StepQP(H, g, J, e, x, lower, upper, damping))
        size = float(np.abs(dx).max())
        if size > trust:
            dx *= trust / size
        x = _to_boundary(x, dx, lower, upper)
        if size < step_tol or (it >= give_up[0] and float(np.abs(e).max()) > give_up[1]):
            break
    # polish the constraints alone: minimum-norm Gauss-Newton steps, min |d|^2 s.t. J d = -e
    # (with g = 0 the scale of H = I does not change the step)
    zero_H, zero_g = np.zeros((m, m)), np.zeros(m)
    for _ in range(6):
        e, J = fn(x, p)
        res = float(np.abs(e).max())
        if res < tol:
            return SqpResult(x, res, it, True)
        dx = step(StepQP(zero_H, zero_g, J, e, x, lower, upper, 1.0))
        x = _to_boundary(x, dx, lower, upper)
    e, _ = fn(x, p)
    res = float(np.abs(e).max())
    return SqpResult(x, res, it, res < tol)


def _to_boundary(x, dx, lower, upper):
    """``x + t dx`` with the largest ``t <= 1`` inside the bounds (then clipped for rounding);
    ``x`` is inside them."""
    full = x + dx
    out = (full > upper) | (full < lower)
    if not out.any():
        return full                 # t = 1: the whole step stays inside
    # only the components the whole step takes out of the box stop it before t = 1
    bound = np.where(dx[out] > 0, upper[out], lower[out])
    t = min(1.0, float(np.min((bound - x[out]) / dx[out])))
    return np.minimum(np.maximum(x + max(t, 0.0) * dx, lower), upper)
