import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.errors import InvalidInput
from optgrasp.grasp import candidates as cand
from optgrasp.grasp import nlp, objective
from optgrasp.grasp.target import box_target


@pytest.fixture(scope="module")
def vm(robot):
    """The residual through CasADi's virtual machine (no compiler involved)."""
    return nlp.residual_function(robot, compile=False)


@pytest.fixture(scope="module")
def target(make_box_pose):
    return box_target(make_box_pose(0.38, -0.22, 0.4, 0.135), (0.095, 0.06, 0.135))


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.booleans())
def test_residual_matches_the_poses_and_its_jacobian(robot, vm, target, seed, flipped):
    rng = np.random.default_rng(seed)
    n = robot.nq
    x = np.concatenate([rng.uniform(robot.lower, robot.upper) for _ in range(3)]
                       + [rng.uniform([-1, -0.5, -0.5, -0.5], [1, 0.5, 0.5, 0.5])])
    post = cand.FLIP if flipped else np.eye(3)
    p = nlp.pack_params(target.frame, cand.R_FAMILY["side"], post, 0.08, 0.1)
    e, J = vm(x, p)
    e, J = e.copy(), J.copy()
    d = nlp.Layout(n).unpack(x)
    G = cand.grasp_pose(target, "side", d.theta, flipped)
    np.testing.assert_allclose(e[:3], robot.fk(d.q)[:3, 3] - G[:3, 3], atol=1e-12)
    P = G.copy()
    P[:3, 3] -= 0.08 * G[:3, 2]
    np.testing.assert_allclose(e[6:9], robot.fk(d.q_pre)[:3, 3] - P[:3, 3], atol=1e-12)
    h = 1e-6
    for k in rng.choice(x.size, 5, replace=False):
        xp, xm = x.copy(), x.copy()
        xp[k] += h
        xm[k] -= h
        fd = (vm(xp, p)[0].copy() - vm(xm, p)[0].copy()) / (2 * h)
        np.testing.assert_allclose(J[:, k], fd, atol=1e-6)


def test_compiled_and_virtual_machine_agree(robot, vm, target):
    fast = nlp.residual_function(robot)
    x = np.linspace(-0.3, 0.3, nlp.Layout(robot.nq).size)
    p = nlp.pack_params(target.frame, cand.R_FAMILY["top"], np.eye(3), 0.08, 0.1)
    e1, J1 = (a.copy() for a in fast(x, p))
    e2, J2 = vm(x, p)
    np.testing.assert_allclose(e1, e2, atol=1e-12)
    np.testing.assert_allclose(J1, J2, atol=1e-12)


def _cost(robot, q_current=None, upright=False):
    n = robot.nq
    lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
    return objective.CostModel(np.full(n, 0.5), np.zeros(n), q_current, 0.3, 0.4, 0.2, 0.1, 0.2,
                         0.5 * (lo + hi), 0.5 * (hi - lo), 0.05, 0.06, upright=upright)


@pytest.mark.parametrize("upright", [False, True])
def test_cost_gradient_matches_finite_differences(robot, upright):
    rng = np.random.default_rng(4)
    n = robot.nq
    cm = _cost(robot, q_current=rng.uniform(robot.lower, robot.upper), upright=upright)
    x = np.concatenate([rng.uniform(robot.lower, robot.upper) for _ in range(3)]
                       + [[0.2, 0.3, 0.4, -0.2]])
    x[:n] += np.sign(x[:n]) * 0.2           # keep |q| away from the smoothing region

    def total(x):
        return sum(cm.terms(x, n).values())

    g, H = cm.model(x, n)
    h = 1e-6
    fd = np.array([(total(x + h * e) - total(x - h * e)) / (2 * h) for e in np.eye(x.size)])
    # the smooth |q| differs from |q| by mu^2 / (2 |q|) in slope at most
    np.testing.assert_allclose(g, fd, atol=5e-3)
    assert np.all(np.linalg.eigvalsh(H) >= -1e-9)


@pytest.mark.parametrize("qp", ["daqp", "proxqp", "active_set"])
def test_sqp_reaches_the_poses_from_a_nearby_start(robot, target, qp):
    from optgrasp.ik.solve import get_solver

    fn = nlp.residual_function(robot)
    geo = get_solver(robot, "geometric")
    theta = np.array([0.0, 0.0, 0.0, 0.0])
    G = cand.grasp_pose(target, "side", theta, True)
    q0 = geo.solve(G).q
    n = robot.nq
    lay = nlp.Layout(n)
    x0 = lay.pack(q0, q0, q0, theta)
    lo = lay.pack_bounds(robot.lower, [-0.2, 0.0, -0.03, -0.03])
    hi = lay.pack_bounds(robot.upper, [0.2, 0.5, 0.02, 0.05])
    p = nlp.pack_params(target.frame, cand.R_FAMILY["side"], cand.FLIP, 0.08, 0.1)
    sol = nlp.solve(fn, p, x0, lo, hi, _cost(robot), n, qp=qp)
    assert sol.converged and sol.residual < 2e-6
    assert np.all(sol.x >= lo) and np.all(sol.x <= hi)
    d = lay.unpack(sol.x)
    q, q_pre = d.q, d.q_pre
    G1 = cand.grasp_pose(target, "side", d.theta, True)
    np.testing.assert_allclose(robot.fk(q)[:3, 3], G1[:3, 3], atol=1e-5)
    np.testing.assert_allclose(robot.fk(q_pre)[:3, 3], G1[:3, 3] - 0.08 * G1[:3, 2], atol=1e-5)


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 9), st.integers(0, 2 ** 31 - 1))
def test_layout_pack_and_unpack_round_trip(n, seed):
    rng = np.random.default_rng(seed)
    lay = nlp.Layout(n)
    q, qp, ql = (rng.uniform(-3, 3, n) for _ in range(3))
    theta = rng.uniform(-1, 1, nlp.N_THETA)
    x = lay.pack(q, qp, ql, theta)
    assert x.shape == (lay.size,) == (3 * n + nlp.N_THETA,)
    d = lay.unpack(x)
    for a, b in ((d.q, q), (d.q_pre, qp), (d.q_lift, ql), (d.theta, theta)):
        np.testing.assert_allclose(a, b, rtol=1e-15, atol=1e-15)
    # the named indices are the theta entries, in x's units (s and h in decimetres)
    assert x[lay.psi] == theta[0] and x[lay.alpha] == theta[1]
    assert x[lay.s] == pytest.approx(theta[2] / nlp.LENGTH_SCALE)
    assert x[lay.h] == pytest.approx(theta[3] / nlp.LENGTH_SCALE)
    np.testing.assert_array_equal(lay.pack(*(x[s] for s in (lay.q, lay.q_pre, lay.q_lift)),
                                           d.theta), x)


def test_layout_rejects_wrong_sizes():
    lay = nlp.Layout(7)
    with pytest.raises(InvalidInput, match=r"three configurations of 7 joints and 4 grasp "
                                           r"parameters, got sizes \[7, 6, 7, 4\]"):
        lay.pack(np.zeros(7), np.zeros(6), np.zeros(7), np.zeros(4))
    with pytest.raises(InvalidInput, match=r"decision vector must have shape \(25,\), got \(24,\)"):
        lay.unpack(np.zeros(24))


def test_params_layout_matches_the_packed_vector(target):
    R_f, post = cand.R_FAMILY["top"], cand.FLIP
    p = nlp.pack_params(target.frame, R_f, post, 0.08, 0.1)
    P = nlp.PARAMS
    assert p.size == P.size
    np.testing.assert_array_equal(p[P.object_rotation].reshape(3, 3, order="F"),
                                  target.frame[:3, :3])
    np.testing.assert_array_equal(p[P.object_position], target.frame[:3, 3])
    np.testing.assert_array_equal(p[P.family_rotation].reshape(3, 3, order="F"), R_f)
    np.testing.assert_array_equal(p[P.post_rotation].reshape(3, 3, order="F"), post)
    assert (p[P.backoff], p[P.lift]) == (0.08, 0.1)
