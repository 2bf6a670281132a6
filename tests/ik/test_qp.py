import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.errors import InvalidInput
from optgrasp.ik.qp import QpIK
from optgrasp.ik.result import IKStatus

unit = st.tuples(*[st.floats(0.0, 1.0)] * 7)


@pytest.fixture(scope="module")
def qp(justina):
    return QpIK(justina)


@settings(max_examples=25, deadline=None)
@given(unit, unit)
def test_one_step_stays_within_limits(justina, qp, in_limits, u, v):
    q = justina.lower + np.asarray(u) * (justina.upper - justina.lower)
    target = justina.fk(justina.lower + np.asarray(v) * (justina.upper - justina.lower))
    dq = qp.step(q, target)
    assert in_limits(justina, q + dq, tol=1e-12)
    assert np.max(np.abs(dq)) <= qp.max_step + 1e-12


def test_step_reduces_a_small_error(justina, qp):
    q = np.array([0.2, 0.4, -0.3, 1.1, 0.5, 0.3, -0.4])
    target = justina.fk(q + 0.02)
    before = np.linalg.norm(qp.pose_error(q, target))
    after = np.linalg.norm(qp.pose_error(q + qp.step(q, target), target))
    assert after < 0.1 * before


def test_converges_from_a_nearby_seed(justina, qp, in_limits):
    q = np.array([0.2, 0.4, -0.3, 1.1, 0.5, 0.3, -0.4])
    res = qp.solve(justina.fk(q), seed=q + 0.1)
    assert res.success and in_limits(justina, res.q)
    assert res.position_error <= 1e-4 and res.orientation_error <= 1e-3


def test_panda_from_mid_limits(panda, in_limits):
    qp = QpIK(panda)
    rng = np.random.default_rng(3)
    results = [qp.solve(panda.fk(q)) for q in panda.random_q(10, rng)]
    assert sum(r.success for r in results) >= 5
    assert all(in_limits(panda, r.q) for r in results)


def test_far_target_is_unreachable(justina, qp):
    T = np.eye(4)
    T[:3, 3] = (5.0, 0.0, 1.0)
    assert qp.solve(T).status is IKStatus.UNREACHABLE


def test_unsolvable_target_is_a_status(justina, qp, unsolvable_target, in_limits):
    res = qp.solve(unsolvable_target(justina))
    assert res.status is IKStatus.NO_CONVERGENCE and in_limits(justina, res.q)


@pytest.mark.parametrize("kwargs, match", [
    (dict(gain=0.0), "gain"), (dict(damping=-1.0), "damping"),
    (dict(max_iterations=0), "max_iterations"), (dict(cost_step=float("nan")), "cost_step")])
def test_bad_settings(justina, kwargs, match):
    with pytest.raises(InvalidInput, match=match):
        QpIK(justina, **kwargs)


def test_bad_q_is_rejected(qp):
    with pytest.raises(InvalidInput, match=r"shape \(7,\)"):
        qp.step(np.zeros(3), np.eye(4))
