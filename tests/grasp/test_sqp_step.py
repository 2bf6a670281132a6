import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.errors import InvalidInput
from optgrasp.grasp.sqp_step import (
    STEPS,
    ActiveSetStep,
    DaqpStep,
    ProxStep,
    StepQP,
    make_step,
)

M, K = 12, 5


def _qp(seed: int, box: float) -> StepQP:
    """A random convex inner QP with x at the centre of a box of half size ``box``."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(M, M))
    x = rng.normal(size=M)
    return StepQP(A @ A.T / M, rng.normal(size=M), rng.normal(size=(K, M)),
                  0.05 * rng.normal(size=K), x, x - box, x + box, 1e-3)


def _kkt_check(qp: StepQP, d: np.ndarray, tol: float) -> None:
    """``d`` solves the QP: fix the variables ``d`` holds at a bound, solve the equality-
    constrained rest in numpy, and check that it gives ``d`` back with multipliers of the
    right sign on the fixed ones (the QP's optimality conditions, without a QP solver)."""
    lb, ub = qp.lower - qp.x, qp.upper - qp.x
    lo, hi = d <= lb + 1e-7, d >= ub - 1e-7
    fixed = lo | hi
    H = qp.H + qp.damping * np.eye(M)
    F = np.flatnonzero(~fixed)
    d_fix = np.where(lo, lb, np.where(hi, ub, 0.0))
    kkt = np.block([[H[np.ix_(F, F)], qp.J[:, F].T], [qp.J[:, F], np.zeros((K, K))]])
    rhs = np.concatenate([-qp.g[F] - H[np.ix_(F, np.flatnonzero(fixed))] @ d_fix[fixed],
                          -qp.e - qp.J[:, fixed] @ d_fix[fixed]])
    sol = np.linalg.lstsq(kkt, rhs, rcond=None)[0]
    ref = d_fix.copy()
    ref[F] = sol[:F.size]
    np.testing.assert_allclose(d, ref, atol=tol)
    # the objective's reduced gradient H d + g + J^T y must push a variable at a lower
    # bound down (>= 0) and one at an upper bound up (<= 0)
    grad = H @ ref + qp.g + qp.J.T @ sol[F.size:]
    assert np.all(grad[lo] >= -tol) and np.all(grad[hi] <= tol)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2 ** 31 - 1))
def test_both_solvers_agree_when_no_bound_is_reached(seed):
    qp = _qp(seed, 1e3)
    a, b = ActiveSetStep(M, K)(qp), ProxStep(M, K)(qp)
    np.testing.assert_allclose(b, a, atol=1e-6)
    assert qp.violation(b)[0] < 1e-8
    _kkt_check(qp, b, 1e-6)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2 ** 31 - 1))
def test_proxqp_step_solves_the_box_constrained_qp(seed):
    qp = _qp(seed, 0.4)
    d = ProxStep(M, K)(qp)
    eq, out = qp.violation(d)
    if eq < 1e-7:       # a feasible QP (some random boxes leave J d = -e out of reach)
        assert out == 0.0
        _kkt_check(qp, d, 1e-5)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2 ** 31 - 1))
def test_daqp_step_gives_the_proxqp_step(seed):
    # the damped model is strictly convex: a feasible QP has one solution, and an
    # infeasible one takes the (also strictly convex) elastic step in both solvers
    qp = _qp(seed, 0.4)
    daqp_step, prox_step = DaqpStep(M, K), ProxStep(M, K)
    d, ref = daqp_step(qp), prox_step(qp)
    np.testing.assert_allclose(d, ref, atol=1e-6)
    assert daqp_step.elastic_steps == prox_step.elastic_steps
    eq, out = qp.violation(d)
    assert out == 0.0
    if daqp_step.elastic_steps == 0:
        assert eq < 1e-8
        _kkt_check(qp, d, 1e-6)


def test_daqp_step_meets_the_poses_as_far_as_the_box_allows():
    # J d = -e needs d[0] = 1 (one equality on one variable), the box stops it at 0.25
    qp = StepQP(np.eye(2), np.zeros(2), np.array([[1.0, 0.0]]), np.array([-1.0]),
                np.zeros(2), np.array([-0.25, -1.0]), np.array([0.25, 1.0]), 1e-3)
    step = DaqpStep(2, 1)
    d = step(qp)
    assert step.elastic_steps == 1 and step.exitflag < 1
    np.testing.assert_allclose(d, [0.25, 0.0], atol=1e-9)


def test_proxqp_warm_start_gives_the_same_steps_as_fresh_solvers():
    warm = ProxStep(M, K)
    for seed in range(5):
        qp = _qp(seed, 1e3)
        np.testing.assert_allclose(warm(qp), ProxStep(M, K)(qp), atol=1e-7)
        assert warm.status == "PROXQP_SOLVED"


def test_objective_and_violation_of_a_step():
    qp = _qp(3, 0.1)
    d = np.zeros(M)
    assert qp.objective(d) == 0.0
    d[0] = 0.3
    eq, out = qp.violation(d)
    assert out == pytest.approx(0.2)
    assert eq == pytest.approx(float(np.max(np.abs(qp.J @ d + qp.e))))


def test_unknown_solver_is_rejected():
    assert set(STEPS) == {"daqp", "proxqp", "active_set"}
    with pytest.raises(InvalidInput, match=r"unknown inner-QP solver 'osqp'; choose from "
                                           r"\['active_set', 'daqp', 'proxqp'\]"):
        make_step("osqp", M, K)
