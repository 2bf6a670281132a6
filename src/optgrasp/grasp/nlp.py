"""One grasp NLP: joint angles of grasp, pre-grasp and lift plus the grasp parameters.

Variables ``x = (q, q_pre, q_lift, psi, alpha, s/0.1, h/0.1)`` (rad, and
decimetres so that every variable has a similar scale). Constraints

    fk(q) = G(theta),  fk(q_pre) = G(theta) Tz(-backoff),  fk(q_lift) = Tup(lift) G(theta)
    lower <= x <= upper

with ``G`` the family's grasp pose of :mod:`optgrasp.grasp.candidates` and
the family's other constraints already folded into the bounds of ``theta``.
The 18 pose residuals and their Jacobian are one CasADi SX function (the
symbolic FK of :mod:`optgrasp.ik.symbolic`), generated as C and cached on
disk (:mod:`optgrasp.ik.compiled`); the object and family enter as
parameters, so the function is built once per robot. The iteration is a
sequential quadratic programme in numpy: each step solves the equality-
constrained KKT system of the cost's local quadratic model on the variables
not held at a bound (a projected active set), inside a trust region.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from optgrasp.ik.compiled import compiled
from optgrasp.ik.symbolic import fk_sx

#: Scale of the length parameters s and h inside x (m per unit).
LENGTH_SCALE = 0.1
N_THETA = 4
N_PARAMS = 9 + 3 + 9 + 9 + 2
_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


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
    n = chain.n
    x = ca.SX.sym("x", 3 * n + N_THETA)
    p = ca.SX.sym("p", N_PARAMS)
    O_R, O_t = ca.reshape(p[:9], 3, 3), p[9:12]
    Rf = ca.reshape(p[12:21], 3, 3)
    Rpost = ca.reshape(p[21:30], 3, 3)
    backoff, lift = p[30], p[31]
    psi, alpha = x[3 * n], x[3 * n + 1]
    s, h = LENGTH_SCALE * x[3 * n + 2], LENGTH_SCALE * x[3 * n + 3]
    Rz = _rot_z_sx(psi)
    R = ca.mtimes(O_R, ca.mtimes(Rz, ca.mtimes(Rf, ca.mtimes(_rot_y_sx(alpha), Rpost))))
    t = ca.mtimes(O_R, Rz[:, 0] * s + ca.vertcat(0, 0, h)) + O_t
    targets = ((R, t), (R, t - backoff * R[:, 2]), (R, t + lift * O_R[:, 2]))
    e = ca.vertcat(*[_pose_residual(fk_sx(chain, x[k * n:(k + 1) * n]), Rk, tk)
                     for k, (Rk, tk) in enumerate(targets)])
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
    """The parameter vector of the residual function."""
    return np.concatenate([object_frame[:3, :3].ravel(order="F"), object_frame[:3, 3],
                           np.asarray(R_family).ravel(order="F"),
                           np.asarray(R_post).ravel(order="F"), [backoff, lift]])


@dataclass(frozen=True)
class CostModel:
    """Weights and references of the grasp objective (see :mod:`optgrasp.grasp.planner`).

    ``joint_w``/``joint_ref``: the thesis' per-joint weights (alpha included)
    and reference posture; ``q_current`` (or None) with ``travel``; the rest
    are plain weights; ``s_norm``/``h_norm`` (m) normalise the centring term.
    The gravity term is ``sin^2(alpha)``, or ``cos^2(alpha)`` when ``upright`` (a top
    grasp of a tall object, whose approach is then along gravity).
    """

    joint_w: NDArray[np.float64]
    joint_ref: NDArray[np.float64]
    q_current: NDArray[np.float64] | None
    travel: float
    approach: float
    limits: float
    centring: float
    gravity: float
    mid: NDArray[np.float64]
    half_range: NDArray[np.float64]
    s_norm: float
    h_norm: float
    mu: float = 1e-2
    upright: bool = False

    def terms(self, x: NDArray[np.float64], n: int) -> dict[str, float]:
        """Each weighted term of the objective at ``x`` (smooth |.| replaced by the exact one)."""
        q, qp, ql, th = x[:n], x[n:2 * n], x[2 * n:3 * n], x[3 * n:]
        u = (x[:3 * n].reshape(3, n) - self.mid) / self.half_range
        out = {
            "joint": float(np.abs(q - self.joint_ref) @ self.joint_w),
            "travel": 0.0 if self.q_current is None else
            self.travel * float(np.sum((q - self.q_current) ** 2)),
            "approach": self.approach * float(np.sum((qp - q) ** 2) + np.sum((ql - q) ** 2)),
            "limits": self.limits * float(np.sum(u ** 4)) / (3 * n),
            "centring": self.centring * float((LENGTH_SCALE * th[2] / self.s_norm) ** 2
                                              + (LENGTH_SCALE * th[3] / self.h_norm) ** 2),
            "gravity": self.gravity * (math.cos(float(th[1])) ** 2 if self.upright
                                       else math.sin(float(th[1])) ** 2),
        }
        return out

    def model(self, x: NDArray[np.float64], n: int) -> tuple[NDArray, NDArray]:
        """Gradient and a positive semi-definite Hessian model of the smoothed objective."""
        m = x.size
        g = np.zeros(m)
        H = np.zeros((m, m))
        q, qp, ql = x[:n], x[n:2 * n], x[2 * n:3 * n]
        d = q - self.joint_ref
        r = np.sqrt(d * d + self.mu * self.mu)
        g[:n] += self.joint_w * d / r
        idx = np.arange(n)
        # curvature of the quadratic majoriser of |d| at d (reweighted least squares): the
        # true curvature mu^2 / r^3 vanishes away from zero and would give huge steps
        H[idx, idx] += self.joint_w / r
        if self.q_current is not None and self.travel > 0:
            g[:n] += 2 * self.travel * (q - self.q_current)
            H[idx, idx] += 2 * self.travel
        if self.approach > 0:
            a = self.approach
            for k, qk in ((1, qp), (2, ql)):
                j = idx + k * n
                diff = qk - q
                g[j] += 2 * a * diff
                g[:n] -= 2 * a * diff
                H[j, j] += 2 * a
                H[idx, idx] += 2 * a
                H[idx, j] -= 2 * a
                H[j, idx] -= 2 * a
        if self.limits > 0:
            u = (x[:3 * n] - np.tile(self.mid, 3)) / np.tile(self.half_range, 3)
            hr = np.tile(self.half_range, 3)
            c = self.limits / (3 * n)
            j = np.arange(3 * n)
            g[j] += c * 4 * u ** 3 / hr
            H[j, j] += c * 12 * u ** 2 / hr ** 2
        t = 3 * n
        ks, kh = LENGTH_SCALE / self.s_norm, LENGTH_SCALE / self.h_norm
        g[t + 2] += 2 * self.centring * ks * ks * x[t + 2]
        g[t + 3] += 2 * self.centring * kh * kh * x[t + 3]
        H[t + 2, t + 2] += 2 * self.centring * ks * ks
        H[t + 3, t + 3] += 2 * self.centring * kh * kh
        sign = -1.0 if self.upright else 1.0
        g[t + 1] += sign * self.gravity * math.sin(2 * x[t + 1])
        H[t + 1, t + 1] += 2 * self.gravity * max(sign * math.cos(2 * x[t + 1]), 0.0)
        return g, H


@dataclass(frozen=True)
class SqpResult:
    """The last iterate ``x``, its residual norm (max |e|), iterations and convergence flag."""

    x: NDArray[np.float64]
    residual: float
    iterations: int
    converged: bool


def solve(fn: Residual, p: NDArray, x0: NDArray, lower: NDArray, upper: NDArray,
          cost: CostModel, n: int, max_iter: int = 30, trust: float = 0.5,
          damping: float = 1e-3, tol: float = 2e-6, step_tol: float = 2e-3,
          give_up: tuple[int, float] = (12, 0.02)) -> SqpResult:
    """Projected-active-set SQP from ``x0`` (see the module docstring).

    Stops when a step is below ``step_tol``, or when the pose residual is still above
    ``give_up[1]`` (m or rad) after ``give_up[0]`` iterations; then a few pure
    constraint steps polish the poses to ``tol``.
    """
    x = np.clip(np.asarray(x0, dtype=float), lower, upper)
    m = x.size
    e = None
    it = 0
    for it in range(1, max_iter + 1):
        e, J = fn(x, p)
        g, H = cost.model(x, n)
        dx = _kkt_step(H, g, J, e, x, lower, upper, damping)
        size = float(np.max(np.abs(dx)))
        if size > trust:
            dx *= trust / size
        x = _to_boundary(x, dx, lower, upper)
        if size < step_tol or (it >= give_up[0] and float(np.max(np.abs(e))) > give_up[1]):
            break
    # polish the constraints alone (minimum-norm Gauss-Newton steps)
    for _ in range(6):
        e, J = fn(x, p)
        if float(np.max(np.abs(e))) < tol:
            break
        dx = _kkt_step(np.zeros((m, m)), np.zeros(m), J, e, x, lower, upper, 1e-8)
        x = _to_boundary(x, dx, lower, upper)
    e, _ = fn(x, p)
    res = float(np.max(np.abs(e)))
    return SqpResult(x, res, it, res < tol)


def _to_boundary(x, dx, lower, upper):
    """``x + t dx`` with the largest ``t <= 1`` inside the bounds (then clipped for rounding)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t_hi = np.where(dx > 0, (upper - x) / dx, np.inf)
        t_lo = np.where(dx < 0, (lower - x) / dx, np.inf)
    t = min(1.0, float(np.min(t_hi)), float(np.min(t_lo)))
    return np.clip(x + max(t, 0.0) * dx, lower, upper)


def _kkt_step(H, g, J, e, x, lower, upper, damping) -> NDArray[np.float64]:
    """The equality-constrained Newton step over the free variables; a variable at a bound
    whose step leaves the box is fixed there and the step solved again. The KKT matrix of
    all variables is assembled once; each pass takes the rows of the free ones."""
    m, ne = x.size, e.size
    K = np.empty((m + ne, m + ne))
    K[:m, :m] = H
    K[:m, :m].flat[::m + 1] += damping
    K[:m, m:] = J.T
    K[m:, :m] = J
    K[m:, m:] = 0.0
    K[m:, m:].flat[::ne + 1] = -1e-10
    rhs_all = np.concatenate([-g, -e])
    at_lo, at_hi = x <= lower + 1e-12, x >= upper - 1e-12
    free = np.ones(m, dtype=bool)
    dx = np.zeros(m)
    for _ in range(m):
        F = np.flatnonzero(free)
        k = F.size
        if k == m:
            A, rhs = K, rhs_all
        else:
            rows = np.concatenate([F, np.arange(m, m + ne)])
            A, rhs = K[np.ix_(rows, rows)], rhs_all[rows]
        try:
            sol = np.linalg.solve(A, rhs)
        except np.linalg.LinAlgError:
            sol = np.linalg.lstsq(A, rhs, rcond=None)[0]
        dx = np.zeros(m)
        dx[F] = sol[:k]
        blocked = (at_lo & (dx < 0)) | (at_hi & (dx > 0))
        if not np.any(blocked & free):
            break
        free &= ~blocked
    return dx
