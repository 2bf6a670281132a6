import casadi as ca
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.ik import fastmath

_y, _x = ca.SX.sym("y"), ca.SX.sym("x")
ATAN2 = ca.Function("atan2", [_y, _x], [fastmath.atan2(_y, _x)])
ACOS = ca.Function("acos", [_x], [fastmath.acos(_x)])
FMAX = ca.Function("fmax", [_y, _x], [fastmath.fmax(_y, _x)])
FMIN = ca.Function("fmin", [_y, _x], [fastmath.fmin(_y, _x)])
SINCOS = ca.Function("sincos", [_x], [fastmath.sin(_x), fastmath.cos(_x)])


def test_atan2_is_within_its_bound_over_all_octants_and_scales():
    rng = np.random.default_rng(4)
    n = 20_000
    y = rng.normal(size=n) * 10.0 ** rng.uniform(-9, 3, n)
    x = rng.normal(size=n) * 10.0 ** rng.uniform(-9, 3, n)
    got = np.asarray(ATAN2.map(n)(y, x)).ravel()
    assert np.abs(got - np.arctan2(y, x)).max() <= fastmath.MAX_ERROR


def test_atan2_on_the_axes_and_at_the_origin():
    for y, x, want in ((0.0, 1.0, 0.0), (1.0, 0.0, np.pi / 2), (-1.0, 0.0, -np.pi / 2),
                       (0.0, -1.0, np.pi), (1.0, 1.0, np.pi / 4), (0.0, 0.0, 0.0)):
        assert abs(float(ATAN2(y, x)) - want) <= fastmath.MAX_ERROR


def test_acos_is_within_its_bound_up_to_the_ends():
    c = np.concatenate([np.linspace(-1.0, 1.0, 4001), 1.0 - np.logspace(-16, 0, 200),
                        -1.0 + np.logspace(-16, 0, 200)])
    got = np.asarray(ACOS.map(c.size)(c)).ravel()
    assert np.abs(got - np.arccos(c)).max() <= fastmath.MAX_ERROR


@settings(max_examples=50, deadline=None)
@given(st.floats(-1e6, 1e6), st.floats(-1e6, 1e6))
def test_fmin_fmax_match_the_builtins(a, b):
    assert float(FMAX(a, b)) == max(a, b)
    assert float(FMIN(a, b)) == min(a, b)


def test_sin_cos_are_within_their_bound_over_many_turns():
    x = np.concatenate([np.linspace(-30.0, 30.0, 60_001),
                        np.arange(-16, 17) * (np.pi / 4)])      # quadrant edges
    s, c = SINCOS.map(x.size)(x)
    assert np.abs(np.asarray(s).ravel() - np.sin(x)).max() <= 1e-13
    assert np.abs(np.asarray(c).ravel() - np.cos(x)).max() <= 1e-13
