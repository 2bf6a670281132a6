"""Numerical IK for any serial arm with CasADi: exact derivatives, compiled, cached.

The problem is

    min_q  sum_i alpha w_i |q_i - r_i|_mu + beta |q - seed|^2
    s.t.   T(q) = T_target,   lower <= q <= upper

with ``|x|_mu`` the smooth absolute value. The forward kinematics is the SX
expression of :mod:`optgrasp.ik.symbolic`. The default backend (``"dls"``) is
a Levenberg-Marquardt iteration on the pose error with joint limits by
projection and the cost descended in the null space of the task, unrolled
``inner`` times into one CasADi function that is generated as C, compiled by
gcc and cached on disk (see :mod:`optgrasp.ik.compiled`); one call from Python
runs ``inner`` iterations and a last pure pose correction. Started far from
the target, CasADi's ``sqpmethod`` (qrqp) and ``ipopt`` were measured less
robust and slower on this problem, so ``backend="sqpmethod"`` or ``"ipopt"``
only polish the feasible point (pose as an equality constraint), which is
kept when the polished one fails the checks or costs more.

Starts: Justina's closed-form solution (on Justina), the seed, mid-limits,
then a fixed pseudo-random sequence (multi-start, deterministic); a start
whose error stops shrinking is abandoned. Targets whose position is outside
a conservative reach sphere (or an optional workspace map) are rejected
before any iteration.
"""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from optgrasp.errors import InvalidInput
from optgrasp.ik.compiled import compiled
from optgrasp.ik.cost import CostWeights
from optgrasp.ik.geometric import GeometricIK
from optgrasp.ik.reach import ReachSphere
from optgrasp.ik.result import (
    ORIENTATION_TOLERANCE,
    POSITION_TOLERANCE,
    IKResult,
    IKStatus,
    SolverBase,
)
from optgrasp.ik.symbolic import fk_sx
from optgrasp.poses import pose_errors
from optgrasp.profile import profile_of

BACKENDS = ("dls", "sqpmethod", "ipopt")
#: pose error (m, or rad / sqrt 2 for the orientation part) at which the DLS iteration's
#: cost descent in the null space has half its gain: it fades as the pose converges
NULL_FADE_ERROR = 0.01


def _pose_error_sx(T, Rt, pt):
    """Position error (m) and the rotation-matrix difference ``vec(R - R_t) / sqrt(2)``
    (about the angle in rad when small; zero only at the target orientation)."""
    ep = T[:3, 3] - pt
    eo = ca.reshape(T[:3, :3] - Rt, 9, 1) / math.sqrt(2.0)
    return ep, eo


class NlpIK(SolverBase):
    """CasADi IK for ``robot`` (any arm from ``load_robot``); targets are 4x4 base-frame poses.

    ``inner`` iterations (plus one pure pose correction) per compiled call, at most
    ``max_calls`` calls per start and ``restarts`` extra starts; ``polish_calls`` more calls of cost
    descent after the pose is met; ``mu`` (rad) smooths |q|; ``null_gain``
    scales the null-space cost step; ``damping`` times |e|^2 is the Levenberg-Marquardt
    damping and ``max_step`` (rad) bounds each joint step. ``compile=False`` uses CasADi's virtual
    machine (no gcc; slower, for tests). ``workspace`` (an ``optgrasp.workspace.Workspace``,
    preferably ``.dilated(1)`` since sampling leaves holes at the border) rejects targets
    whose position lies in no reached voxel, after the reach sphere.
    """

    method = "nlp"

    def __init__(self, robot, backend: str = "dls", inner: int = 8, max_calls: int = 6,
                 restarts: int = 80, polish_calls: int = 1, mu: float = 1e-2,
                 null_gain: float = 0.05, damping: float = 1.0, max_step: float = 0.5,
                 compile: bool = True, seed: int = 0, workspace=None,
                 position_tolerance: float = POSITION_TOLERANCE,
                 orientation_tolerance: float = ORIENTATION_TOLERANCE) -> None:
        if backend not in BACKENDS:
            raise InvalidInput(f"unknown NLP backend {backend!r}; choose one of {BACKENDS}")
        for name, v, lo in (("inner", inner, 1), ("max_calls", max_calls, 1),
                            ("restarts", restarts, 0), ("polish_calls", polish_calls, 0)):
            if int(v) != v or v < lo:
                raise InvalidInput(f"{name} must be an integer >= {lo}, got {v!r}")
        if not (mu > 0 and null_gain >= 0 and damping > 0 and max_step > 0):
            raise InvalidInput(f"mu, damping and max_step must be > 0 and null_gain >= 0, got "
                               f"mu={mu!r}, null_gain={null_gain!r}, damping={damping!r}, "
                               f"max_step={max_step!r}")
        self.robot, self.backend = robot, backend
        self.inner, self.max_calls, self.restarts = int(inner), int(max_calls), int(restarts)
        self.iteration_unit = self.inner  # each call runs ``inner`` iterations
        self.polish_calls, self.mu, self.null_gain = int(polish_calls), float(mu), null_gain
        self.damping, self.max_step = float(damping), float(max_step)
        self.position_tolerance = position_tolerance
        self.orientation_tolerance = orientation_tolerance
        self.n = robot.nq
        self.lo = np.array(robot.lower, dtype=float)
        self.hi = np.array(robot.upper, dtype=float)
        self.reach = ReachSphere.from_chain(robot.chain)
        self.workspace = workspace
        rng = np.random.default_rng(seed)
        self._starts = rng.uniform(self.lo, self.hi, size=(max(self.restarts, 1), self.n))
        self._geometric = None
        if profile_of(robot).closed_form_ik:
            self._geometric = GeometricIK(robot, compile=compile, search="golden",
                                          position_tolerance=position_tolerance,
                                          orientation_tolerance=orientation_tolerance)
        step = self._build_step()
        self._fn = compiled(step, tag=f"{robot.name}") if compile else step
        self._nlpsol = self._build_nlpsol() if backend != "dls" else None
        self._maps: dict = {}           # the step mapped over many targets (nlp_batch)
        # zero-copy evaluation on preallocated arrays: a third of the plain call's time
        self._p = np.zeros(12 + 3 * self.n + 1)
        self._q_in, self._q_out, self._e_out = np.zeros(self.n), np.zeros(self.n), np.zeros(12)
        self._buf, self._eval = self._fn.buffer()
        for i, arr in enumerate((self._q_in, self._p)):
            self._buf.set_arg(i, memoryview(arr))
        for i, arr in enumerate((self._q_out, self._e_out)):
            self._buf.set_res(i, memoryview(arr))
        self.settings = {"backend": backend, "inner": self.inner, "max_calls": self.max_calls,
                         "restarts": self.restarts, "polish_calls": self.polish_calls,
                         "mu": self.mu, "null_gain": null_gain, "damping": self.damping,
                         "max_step": self.max_step, "compiled": bool(compile)}

    # -- symbolic problem ---------------------------------------------------------------
    def _symbols(self):
        n = self.n
        P = ca.SX.sym("p", 12 + 3 * n + 1)
        Rt = ca.reshape(P[:9], 3, 3)
        return P, Rt, P[9:12], P[12:12 + n], P[12 + n:12 + 2 * n], P[12 + 2 * n:12 + 3 * n], \
            P[12 + 3 * n]

    def _cost_sx(self, q, w, r, seed, beta):
        d = q - r
        return ca.dot(w, ca.sqrt(d * d + self.mu ** 2) - self.mu) + beta * ca.sumsqr(q - seed)

    def _build_step(self) -> ca.Function:
        n = self.n
        P, Rt, pt, w, r, seed, beta = self._symbols()
        q = ca.SX.sym("q", n)
        ep, eo = _pose_error_sx(fk_sx(self.robot.chain, q), Rt, pt)
        e = ca.vertcat(ep, eo)
        J = ca.jacobian(e, q)
        grad = ca.gradient(self._cost_sx(q, w, r, seed, beta), q)
        err_fn = ca.Function("err", [q, P], [e, J, grad])
        lo, hi = ca.DM(self.lo), ca.DM(self.hi)
        qk = q
        for k in range(self.inner + 1):
            ek, Jk, gk = err_fn(qk, P)
            e2 = ca.sumsqr(ek)
            JtJ = ca.mtimes(Jk.T, Jk)
            A = JtJ + (self.damping * e2 + 1e-6) * ca.SX.eye(n)
            # Levenberg-Marquardt step on the pose error plus cost descent projected on
            # the (damped) null space: g - (J^T J + l I)^-1 J^T J g
            dq = -ca.solve(A, ca.mtimes(Jk.T, ek))
            if k < self.inner:      # the last step is a pure pose correction
                gain = self.null_gain / (1.0 + e2 / NULL_FADE_ERROR ** 2)
                dq = dq - gain * (gk - ca.solve(A, ca.mtimes(JtJ, gk)))
            scale = ca.fmin(1.0, self.max_step / ca.fmax(ca.norm_inf(dq), 1e-12))
            qk = ca.fmin(ca.fmax(qk + scale * dq, lo), hi)
        eK, _, _ = err_fn(qk, P)
        name = f"ik_dls_{self.robot.name}_{n}"
        return ca.Function(name, [q, P], [qk, eK], ["q0", "p"], ["q", "e"])

    def _build_nlpsol(self):
        P, Rt, pt, w, r, seed, beta = self._symbols()
        q = ca.SX.sym("q", self.n)
        T = fk_sx(self.robot.chain, q)
        E = ca.mtimes(Rt.T, T[:3, :3])
        g = ca.vertcat(T[:3, 3] - pt, 0.5 * ca.vertcat(E[2, 1] - E[1, 2], E[0, 2] - E[2, 0],
                                                        E[1, 0] - E[0, 1]))
        nlp = {"x": q, "p": P, "f": self._cost_sx(q, w, r, seed, beta), "g": g}
        quiet = {"print_time": False, "error_on_fail": False}
        if self.backend == "ipopt":
            opts = dict(quiet, ipopt={"print_level": 0, "sb": "yes", "max_iter": 50,
                                      "tol": 1e-9})
        else:
            opts = dict(quiet, qpsol="qrqp", print_header=False, print_iteration=False,
                        print_status=False, max_iter=30, convexify_strategy="eigen-reflect",
                        qpsol_options={"print_iter": False, "print_header": False,
                                       "print_info": False, "error_on_fail": False})
        return ca.nlpsol(f"ik_{self.backend}", self.backend, nlp, opts)

    # -- solving ------------------------------------------------------------------------
    def _params(self, target, w, r, seed, beta):
        p = self._p
        n = self.n
        p[:9] = target[:3, :3].ravel(order="F")
        p[9:12] = target[:3, 3]
        p[12:12 + n], p[12 + n:12 + 2 * n] = w, r
        p[12 + 2 * n:12 + 3 * n] = seed if seed is not None else 0.0
        p[12 + 3 * n] = beta
        return p

    def _step(self, q):
        """``inner`` + 1 compiled iterations from ``q`` on the current parameters ``self._p``:
        (new q, pose error there), both fresh arrays."""
        self._q_in[:] = q
        self._eval()
        return self._q_out.copy(), self._e_out.copy()

    def _met(self, e) -> bool:
        ep = math.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2)
        eo = math.sqrt(float(e[3:] @ e[3:]))
        # eo ~ angle: the margin keeps the pinocchio check below the tolerance
        return ep < 0.5 * self.position_tolerance and eo < 0.5 * self.orientation_tolerance

    def _starts_for(self, target, seed, weights):
        """Starting points ``(q, known_feasible)``: Justina's closed form (its cost counts the
        seed term), the seed, mid-limits, then the fixed pseudo-random sequence."""
        if self._geometric is not None:
            g = self._geometric.solve(target, seed, weights, validate=False)
            if g.status is IKStatus.UNREACHABLE:
                return
            if g.q is not None:
                yield g.q, g.success
        if seed is not None:
            yield seed, False
        yield 0.5 * (self.lo + self.hi), False
        for q in self._starts[: self.restarts]:
            yield q, False

    def _cost(self, q, w, r, seed, beta) -> float:
        c = float(np.abs(q - r) @ w)
        if beta > 0.0:
            d = q - seed
            c += beta * float(d @ d)
        return c

    def solve(self, target: ArrayLike, seed: ArrayLike | None = None,
              weights: CostWeights | None = None, *, validate: bool = True) -> IKResult:
        """Low-cost in-limit solution for ``target`` (4x4 tool pose, base frame)."""
        t0 = time.perf_counter()
        target, seed, weights = self._inputs(target, seed, weights, validate)
        w, r = weights.joint_weights(self.n), weights.reference_posture(self.n)
        beta = weights.seed_weight if seed is not None else 0.0
        if not self.reach.contains(target[:3, 3]):
            return self._result(IKStatus.UNREACHABLE, None, target, weights, 0, t0,
                                "target position outside the reach sphere")
        if self.workspace is not None and not self.workspace.is_reachable(target[:3, 3]):
            return self._result(IKStatus.UNREACHABLE, None, target, weights, 0, t0,
                                "target position outside the workspace map")
        p = self._params(target, w, r, seed, beta)
        calls, best_q, best_e = 0, None, math.inf
        for q0, feasible in self._starts_for(target, seed, weights):
            q = np.clip(q0, self.lo, self.hi)
            if not feasible:
                prev = math.inf
                for _ in range(self.max_calls):
                    q, e = self._step(q)
                    calls += 1
                    if self._met(e):
                        feasible = True
                        break
                    e_norm = float(e @ e)
                    if e_norm > 0.25 * prev:      # stalled (a limit, a local minimum)
                        break
                    prev = e_norm
                e_norm = float(e @ e)
                if e_norm < best_e:
                    best_q, best_e = q, e_norm
            if not feasible:
                continue
            cost = self._cost(q, w, r, seed, beta)
            for _ in range(self.polish_calls):
                q2, e2 = self._step(q)
                calls += 1
                c2 = self._cost(q2, w, r, seed, beta)
                if not (self._met(e2) and c2 < cost):
                    break
                q, cost = q2, c2
            if self._nlpsol is not None:
                q = self._polish(q, p, target, cost, (w, r, seed, beta))
            return self._result(IKStatus.SOLVED, q, target, weights, calls, t0, "")
        if best_q is None:
            return self._result(IKStatus.UNREACHABLE, None, target, weights, calls, t0,
                                "wrist centre out of reach")
        return self._result(IKStatus.NO_CONVERGENCE, best_q, target, weights, calls, t0,
                            f"pose not met from {1 + self.restarts} starts")

    def _polish(self, q, p, target, cost, cost_args):
        sol = self._nlpsol(x0=q, p=p, lbx=self.lo, ubx=self.hi, lbg=0.0, ubg=0.0)
        qn = np.clip(sol["x"].full().ravel(), self.lo, self.hi)
        pe, oe = pose_errors(self.robot.fk(qn), target)
        if (pe <= 0.5 * self.position_tolerance and oe <= 0.5 * self.orientation_tolerance
                and self._cost(qn, *cost_args) < cost):
            return qn
        return q
