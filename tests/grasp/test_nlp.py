import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.grasp import candidates as cand
from optgrasp.grasp import nlp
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
    theta = x[3 * n:] * np.array([1, 1, nlp.LENGTH_SCALE, nlp.LENGTH_SCALE])
    G = cand.grasp_pose(target, "side", theta, flipped)
    np.testing.assert_allclose(e[:3], robot.fk(x[:n])[:3, 3] - G[:3, 3], atol=1e-12)
    P = G.copy()
    P[:3, 3] -= 0.08 * G[:3, 2]
    np.testing.assert_allclose(e[6:9], robot.fk(x[n:2 * n])[:3, 3] - P[:3, 3], atol=1e-12)
    h = 1e-6
    for k in rng.choice(x.size, 5, replace=False):
        xp, xm = x.copy(), x.copy()
        xp[k] += h
        xm[k] -= h
        fd = (vm(xp, p)[0].copy() - vm(xm, p)[0].copy()) / (2 * h)
        np.testing.assert_allclose(J[:, k], fd, atol=1e-6)


def test_compiled_and_virtual_machine_agree(robot, vm, target):
    fast = nlp.residual_function(robot)
    x = np.linspace(-0.3, 0.3, 3 * robot.nq + nlp.N_THETA)
    p = nlp.pack_params(target.frame, cand.R_FAMILY["top"], np.eye(3), 0.08, 0.1)
    e1, J1 = (a.copy() for a in fast(x, p))
    e2, J2 = vm(x, p)
    np.testing.assert_allclose(e1, e2, atol=1e-12)
    np.testing.assert_allclose(J1, J2, atol=1e-12)


def _cost(robot, q_current=None, upright=False):
    n = robot.nq
    lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
    return nlp.CostModel(np.full(n, 0.5), np.zeros(n), q_current, 0.3, 0.4, 0.2, 0.1, 0.2,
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


def test_sqp_reaches_the_poses_from_a_nearby_start(robot, target):
    from optgrasp.ik.solve import get_solver

    fn = nlp.residual_function(robot)
    geo = get_solver(robot, "geometric")
    theta = np.array([0.0, 0.0, 0.0, 0.0])
    G = cand.grasp_pose(target, "side", theta, True)
    q0 = geo.solve(G).q
    n = robot.nq
    scale = np.array([1, 1, 1 / nlp.LENGTH_SCALE, 1 / nlp.LENGTH_SCALE])
    x0 = np.concatenate([q0, q0, q0, theta * scale])
    lo = np.concatenate([np.tile(robot.lower, 3), np.array([-0.2, 0.0, -0.03, -0.03]) * scale])
    hi = np.concatenate([np.tile(robot.upper, 3), np.array([0.2, 0.5, 0.02, 0.05]) * scale])
    p = nlp.pack_params(target.frame, cand.R_FAMILY["side"], cand.FLIP, 0.08, 0.1)
    sol = nlp.solve(fn, p, x0, lo, hi, _cost(robot), n)
    assert sol.converged and sol.residual < 2e-6
    assert np.all(sol.x >= lo) and np.all(sol.x <= hi)
    q, q_pre = sol.x[:n], sol.x[n:2 * n]
    G1 = cand.grasp_pose(target, "side", sol.x[3 * n:] / scale, True)
    np.testing.assert_allclose(robot.fk(q)[:3, 3], G1[:3, 3], atol=1e-5)
    np.testing.assert_allclose(robot.fk(q_pre)[:3, 3], G1[:3, 3] - 0.08 * G1[:3, 2], atol=1e-5)
