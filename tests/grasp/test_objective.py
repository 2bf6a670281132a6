import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.grasp import objective
from optgrasp.grasp.nlp import LENGTH_SCALE, Layout
from optgrasp.robot import load_robot

ROBOT = load_robot()
N = ROBOT.nq


def _model(upright=False, clear_model=(math.inf, 0.0, 3), clearance=0.0, limits=0.2):
    lo, hi = np.asarray(ROBOT.lower), np.asarray(ROBOT.upper)
    return objective.CostModel(
        np.linspace(0.3, 0.9, N), np.linspace(-0.2, 0.2, N), np.zeros(N), 0.3, 0.4, limits,
        0.1, 0.2, 0.5 * (lo + hi), 0.5 * (hi - lo), 0.05, 0.06, upright=upright,
        clearance=clearance, clear_model=clear_model, clear_floor=0.004)


def _expected(cm, x):
    """The gradient and Hessian model written out term by term (numpy)."""
    L = Layout(N)
    H0, g0 = cm._quadratic(N)
    g, H = H0 @ x + g0, H0.copy()
    d = x[:N] - cm.joint_ref
    r = np.sqrt(d * d + cm.mu ** 2)
    g[:N] += cm.joint_w * d / r
    H[range(N), range(N)] += cm.joint_w / r
    mid, hr = np.tile(cm.mid, 3), np.tile(cm.half_range, 3)
    u = (x[:3 * N] - mid) / hr
    c = cm.limits / (3 * N)
    g[:3 * N] += 4 * c * u ** 3 / hr
    H[range(3 * N), range(3 * N)] += 12 * c * u ** 2 / hr ** 2
    sign = -1.0 if cm.upright else 1.0
    a = L.alpha
    g[a] += sign * cm.gravity * math.sin(2 * x[a])
    H[a, a] += 2 * cm.gravity * max(sign * math.cos(2 * x[a]), 0.0)
    c0, slope, k = cm.clear_model
    if math.isfinite(c0) and cm.clearance:
        i = L.theta.start + k
        free = c0 + slope * LENGTH_SCALE * x[i]
        short = max(0.0, objective.CLEARANCE_COMFORT * cm.clear_floor - free) / cm.clear_floor
        ds = -slope * LENGTH_SCALE / cm.clear_floor if short > 0 else 0.0
        g[i] += 2 * cm.clearance * short * ds
        H[i, i] += 2 * cm.clearance * ds * ds
    return g, H


MODELS = [_model(), _model(upright=True), _model(limits=0.0),
          _model(clear_model=(0.006, -0.5, 3), clearance=0.7),
          _model(clear_model=(0.02, 0.3, 2), clearance=0.7, upright=True)]


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), which=st.integers(0, len(MODELS) - 1))
def test_compiled_model_equals_the_terms_written_out(seed, which):
    rng = np.random.default_rng(seed)
    cm = MODELS[which]
    x = np.concatenate([rng.uniform(ROBOT.lower, ROBOT.upper) for _ in range(3)]
                       + [rng.uniform(-1.0, 1.0, 4)])
    g, H = cm.model(x, N)
    g_ref, H_ref = _expected(cm, x)
    np.testing.assert_allclose(g, g_ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(H, H_ref, rtol=1e-12, atol=1e-12)


def test_model_arrays_are_the_callers_own():
    cm = MODELS[3]
    x = np.zeros(Layout(N).size)
    g1, H1 = cm.model(x, N)
    kept = g1.copy(), H1.copy()
    cm.model(x + 0.3, N)
    np.testing.assert_array_equal(g1, kept[0])
    np.testing.assert_array_equal(H1, kept[1])


@pytest.mark.parametrize("cm", MODELS[3:])
def test_the_clearance_term_counts_only_below_its_comfort(cm):
    c0, slope, k = cm.clear_model
    i = Layout(N).theta.start + k
    without = replace(cm, clearance=0.0)
    comfort = objective.CLEARANCE_COMFORT * cm.clear_floor
    x = np.zeros(Layout(N).size)
    for free, counts in ((comfort + 0.01, False), (comfort - 0.001, True)):
        x[i] = (free - c0) / (slope * LENGTH_SCALE)     # theta[k] giving that clearance
        (g, H), (g0, H0) = cm.model(x, N), without.model(x, N)
        assert bool(cm.terms(x, N)["clearance"] > 0) is counts
        assert bool(abs(g[i] - g0[i]) > 1e-3) is counts
        assert bool(H[i, i] > H0[i, i] + 1e-3) is counts
        np.testing.assert_array_equal(np.delete(g, i), np.delete(g0, i))


@pytest.mark.parametrize("upright", [False, True])
def test_cost_gradient_matches_finite_differences(robot, cost_model, upright):
    rng = np.random.default_rng(4)
    n = robot.nq
    cm = cost_model(q_current=rng.uniform(robot.lower, robot.upper), upright=upright)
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
