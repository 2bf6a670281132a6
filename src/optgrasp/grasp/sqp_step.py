"""The grasp SQP's inner QP and the solvers of it.

Each SQP iteration of :func:`optgrasp.grasp.nlp.solve` takes the step ``d`` of

    min 0.5 d^T (H + damping I) d + g^T d   s.t.   J d = -e,   lower - x <= d <= upper - x

(the cost's local quadratic model, the linearised pose residual and the box of
the variables). Three solvers of it share the call ``step(qp) -> d``:

* :class:`DaqpStep` (the default): DAQP's dual active-set method, the box as simple
  bounds and ``J d = -e`` as equality constraints; it reports an infeasible QP itself,
  which then takes the elastic step below (with DAQP on the box alone). It gives
  ProxQP's steps (to its tolerance) in a fifth of the time on these small dense QPs.
* :class:`ProxStep`: proxsuite's dense ProxQP with the box as box
  constraints, one solver object per SQP solve, updated and warm-started from the
  previous step at every iteration. A QP whose linearised poses cannot be met inside
  the box (far from a solution; proxsuite reports it primal infeasible) takes the
  elastic step instead: the box-constrained QP with ``J d = -e`` replaced by the
  penalty ``(rho / 2) |J d + e|^2`` (rho = :data:`ELASTIC_WEIGHT`), which meets the
  poses as far as the box allows. (proxsuite's own closest-feasible mode takes up to
  0.7 s on such QPs.)
* :class:`ActiveSetStep`: the earlier hand-written loop, kept as the baseline of
  ``benchmarks/grasp_qp.py``: the equality-constrained KKT system over the variables
  not held at a bound, fixing a bound variable whose step leaves the box; a free
  variable may step past its bound (the SQP then shortens the step to the box).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import daqp
import numpy as np
from numpy.typing import NDArray
from proxsuite import proxqp

from optgrasp.errors import InvalidInput


@dataclass(frozen=True, eq=False)
class StepQP:
    """One inner QP: the model ``H`` (m x m, PSD), ``g`` (m), the residual ``e`` (k) and
    its Jacobian ``J`` (k x m) at ``x`` inside ``lower <= x <= upper``, and ``damping``
    added to H's diagonal."""

    H: NDArray[np.float64]
    g: NDArray[np.float64]
    J: NDArray[np.float64]
    e: NDArray[np.float64]
    x: NDArray[np.float64]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    damping: float

    def objective(self, d: NDArray[np.float64]) -> float:
        """The QP's objective at the step ``d``."""
        Hd = self.H @ d + self.damping * d
        return float(0.5 * d @ Hd + self.g @ d)

    def violation(self, d: NDArray[np.float64]) -> tuple[float, float]:
        """(max |J d + e|, largest step (in x's units) past the box) of ``d``."""
        eq = float(np.max(np.abs(self.J @ d + self.e)))
        out = np.maximum(self.lower - self.x - d, d - (self.upper - self.x))
        return eq, float(max(0.0, np.max(out)))


class ActiveSetStep:
    """The hand-written projected active-set solve (see the module docstring)."""

    name = "active_set"

    def __init__(self, m: int, k: int) -> None:
        self.m, self.k = m, k

    def __call__(self, qp: StepQP) -> NDArray[np.float64]:
        m, ne = self.m, self.k
        K = np.empty((m + ne, m + ne))
        K[:m, :m] = qp.H
        K[:m, :m].flat[::m + 1] += qp.damping
        K[:m, m:] = qp.J.T
        K[m:, :m] = qp.J
        K[m:, m:] = 0.0
        K[m:, m:].flat[::ne + 1] = -1e-10
        rhs_all = np.concatenate([-qp.g, -qp.e])
        at_lo, at_hi = qp.x <= qp.lower + 1e-12, qp.x >= qp.upper - 1e-12
        free = np.ones(m, dtype=bool)
        dx = np.zeros(m)
        for _ in range(m):
            F = np.flatnonzero(free)
            if F.size == m:
                A, rhs = K, rhs_all
            else:
                rows = np.concatenate([F, np.arange(m, m + ne)])
                A, rhs = K[np.ix_(rows, rows)], rhs_all[rows]
            try:
                sol = np.linalg.solve(A, rhs)
            except np.linalg.LinAlgError:
                sol = np.linalg.lstsq(A, rhs, rcond=None)[0]
            dx = np.zeros(m)
            dx[F] = sol[:F.size]
            blocked = (at_lo & (dx < 0)) | (at_hi & (dx > 0))
            if not np.any(blocked & free):
                break
            free &= ~blocked
        return dx


#: Weight (per (m or rad)^2 of pose residual) of the elastic step's penalty: the cost
#: model's curvature is of order 1, so the poses dominate.
ELASTIC_WEIGHT = 1e4


class ProxStep:
    """proxsuite's dense ProxQP on the inner QP, warm-started from its previous step.

    ``eps_abs``: proxsuite's absolute accuracy (primal and dual residuals); ``max_iter``
    of its outer loop. A QP that is not solved within it (infeasible) takes the elastic
    step (see the module docstring).
    """

    name = "proxqp"

    def __init__(self, m: int, k: int, eps_abs: float = 1e-9, max_iter: int = 100) -> None:
        self.m, self.k = m, k
        self._qp = proxqp.dense.QP(m, k, 0, True)
        s = self._qp.settings
        s.eps_abs, s.eps_rel, s.max_iter = eps_abs, 0.0, max_iter
        s.initial_guess = proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS
        self._elastic = proxqp.dense.QP(m, 0, 0, True)
        e = self._elastic.settings
        e.eps_abs, e.eps_rel, e.max_iter = eps_abs, 0.0, max_iter
        self._ready = False
        self._eye = np.eye(m)
        self.elastic_steps = 0

    def __call__(self, qp: StepQP) -> NDArray[np.float64]:
        H = qp.H + qp.damping * self._eye
        lb, ub = qp.lower - qp.x, qp.upper - qp.x
        if self._ready:
            self._qp.update(H, qp.g, qp.J, -qp.e, None, None, None, lb, ub)
            self._qp.solve()
        else:
            self._qp.init(H, qp.g, qp.J, -qp.e, None, None, None, lb, ub)
            self._qp.solve()
            # only once a result exists (proxsuite 0.8 crashes warm-starting from none)
            self._qp.settings.initial_guess = \
                proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            self._ready = True
        if self._qp.results.info.status != proxqp.QPSolverOutput.PROXQP_SOLVED:
            self.elastic_steps += 1
            return self._elastic_step(qp, H, lb, ub)
        # proxsuite meets the box to its tolerance only: a variable at its bound stepping out
        # by 1e-11 would stop the whole step at the bound (nlp._to_boundary)
        return np.clip(self._qp.results.x, lb, ub)

    def _elastic_step(self, qp: StepQP, H, lb, ub) -> NDArray[np.float64]:
        """The box-constrained step with the poses as the penalty ELASTIC_WEIGHT |J d + e|^2/2."""
        JT = qp.J.T
        self._elastic.init(H + ELASTIC_WEIGHT * (JT @ qp.J), qp.g + ELASTIC_WEIGHT * (JT @ qp.e),
                           None, None, None, None, None, lb, ub)
        self._elastic.solve()
        return np.clip(self._elastic.results.x, lb, ub)

    @property
    def status(self) -> str:
        """proxsuite's status of the last solve (e.g. ``PROXQP_SOLVED``)."""
        return self._qp.results.info.status.name


class DaqpStep:
    """DAQP (dual active set) on the inner QP; an infeasible one takes the elastic step
    (see the module docstring). ``primal_tol``: DAQP's primal feasibility tolerance (the
    equalities and the box are met to it); ``elastic_steps`` counts the elastic steps."""

    name = "daqp"

    def __init__(self, m: int, k: int, primal_tol: float = 1e-9) -> None:
        self.m, self.k, self.primal_tol = m, k, float(primal_tol)
        self._damped: dict[float, NDArray[np.float64]] = {}   # damping -> damping * I
        self._sense = np.concatenate([np.zeros(m, np.intc), np.full(k, 5, np.intc)])
        self._box_sense = np.zeros(m, np.intc)
        self._no_rows = np.zeros((0, m))
        # the bounds of the box (m) and of the equalities (k), filled at every call
        self._upper, self._lower = np.empty(m + k), np.empty(m + k)
        self.exitflag = 0
        self.elastic_steps = 0

    def __call__(self, qp: StepQP) -> NDArray[np.float64]:
        eye = self._damped.get(qp.damping)
        if eye is None:
            eye = self._damped[qp.damping] = qp.damping * np.eye(self.m)
        H = qp.H + eye
        m, bu, bl = self.m, self._upper, self._lower
        np.subtract(qp.upper, qp.x, out=bu[:m])
        np.subtract(qp.lower, qp.x, out=bl[:m])
        np.negative(qp.e, out=bu[m:])
        bl[m:] = bu[m:]
        lb, ub = bl[:m], bu[:m]
        d, _, self.exitflag, _ = daqp.solve(H, qp.g, np.ascontiguousarray(qp.J), bu, bl,
                                            self._sense, primal_tol=self.primal_tol)
        if self.exitflag < 1:
            self.elastic_steps += 1
            JT = qp.J.T
            d, _, flag, _ = daqp.solve(H + ELASTIC_WEIGHT * (JT @ qp.J),
                                       qp.g + ELASTIC_WEIGHT * (JT @ qp.e), self._no_rows,
                                       ub, lb, self._box_sense, primal_tol=self.primal_tol)
            if flag < 1:    # never seen (the box QP is strictly convex, d = 0 feasible):
                return np.zeros(self.m)     # no step, which ends the SQP
        # DAQP meets the box to its tolerance only (see ProxStep)
        return np.minimum(np.maximum(d, lb), ub)


#: The inner-QP solvers by name: ``factory(m, k)`` for m variables and k equalities.
STEPS: dict[str, Callable[[int, int], Callable[[StepQP], NDArray[np.float64]]]] = {
    DaqpStep.name: DaqpStep,
    ProxStep.name: ProxStep,
    ActiveSetStep.name: ActiveSetStep,
}


def make_step(name: str, m: int, k: int) -> Callable[[StepQP], NDArray[np.float64]]:
    """A fresh inner-QP solver ``name`` (one of :data:`STEPS`) for m variables, k equalities."""
    if name not in STEPS:
        raise InvalidInput(f"unknown inner-QP solver {name!r}; choose from {sorted(STEPS)}")
    return STEPS[name](m, k)
