import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.grasp import candidates as cand
from optgrasp.grasp import nlp
from optgrasp.grasp.layout import Layout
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
    d = Layout(n).unpack(x)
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
    x = np.linspace(-0.3, 0.3, Layout(robot.nq).size)
    p = nlp.pack_params(target.frame, cand.R_FAMILY["top"], np.eye(3), 0.08, 0.1)
    e1, J1 = (a.copy() for a in fast(x, p))
    e2, J2 = vm(x, p)
    np.testing.assert_allclose(e1, e2, atol=1e-12)
    np.testing.assert_allclose(J1, J2, atol=1e-12)


@pytest.mark.parametrize("qp", ["daqp", "proxqp", "active_set"])
def test_sqp_reaches_the_poses_from_a_nearby_start(robot, target, cost_model, qp):
    from optgrasp.ik.solve import get_solver

    fn = nlp.residual_function(robot)
    geo = get_solver(robot, "geometric")
    theta = np.array([0.0, 0.0, 0.0, 0.0])
    G = cand.grasp_pose(target, "side", theta, True)
    q0 = geo.solve(G).q
    n = robot.nq
    lay = Layout(n)
    x0 = lay.pack(q0, q0, q0, theta)
    lo = lay.pack_bounds(robot.lower, [-0.2, 0.0, -0.03, -0.03])
    hi = lay.pack_bounds(robot.upper, [0.2, 0.5, 0.02, 0.05])
    p = nlp.pack_params(target.frame, cand.R_FAMILY["side"], cand.FLIP, 0.08, 0.1)
    sol = nlp.solve(fn, p, x0, lo, hi, cost_model(), n, qp=qp)
    assert sol.converged and sol.residual < 2e-6
    assert np.all(sol.x >= lo) and np.all(sol.x <= hi)
    d = lay.unpack(sol.x)
    q, q_pre = d.q, d.q_pre
    G1 = cand.grasp_pose(target, "side", d.theta, True)
    np.testing.assert_allclose(robot.fk(q)[:3, 3], G1[:3, 3], atol=1e-5)
    np.testing.assert_allclose(robot.fk(q_pre)[:3, 3], G1[:3, 3] - 0.08 * G1[:3, 2], atol=1e-5)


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
