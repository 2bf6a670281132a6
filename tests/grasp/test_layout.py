import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.errors import InvalidInput
from optgrasp.grasp.layout import LENGTH_SCALE, N_THETA, Layout


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 9), st.integers(0, 2 ** 31 - 1))
def test_layout_pack_and_unpack_round_trip(n, seed):
    rng = np.random.default_rng(seed)
    lay = Layout(n)
    q, qp, ql = (rng.uniform(-3, 3, n) for _ in range(3))
    theta = rng.uniform(-1, 1, N_THETA)
    x = lay.pack(q, qp, ql, theta)
    assert x.shape == (lay.size,) == (3 * n + N_THETA,)
    d = lay.unpack(x)
    for a, b in ((d.q, q), (d.q_pre, qp), (d.q_lift, ql), (d.theta, theta)):
        np.testing.assert_allclose(a, b, rtol=1e-15, atol=1e-15)
    # the named indices are the theta entries, in x's units (s and h in decimetres)
    assert x[lay.psi] == theta[0] and x[lay.alpha] == theta[1]
    assert x[lay.s] == pytest.approx(theta[2] / LENGTH_SCALE)
    assert x[lay.h] == pytest.approx(theta[3] / LENGTH_SCALE)
    np.testing.assert_array_equal(lay.pack(*(x[s] for s in (lay.q, lay.q_pre, lay.q_lift)),
                                           d.theta), x)


def test_layout_rejects_wrong_sizes():
    lay = Layout(7)
    with pytest.raises(InvalidInput, match=r"three configurations of 7 joints and 4 grasp "
                                           r"parameters, got sizes \[7, 6, 7, 4\]"):
        lay.pack(np.zeros(7), np.zeros(6), np.zeros(7), np.zeros(4))
    with pytest.raises(InvalidInput, match=r"decision vector must have shape \(25,\), got \(24,\)"):
        lay.unpack(np.zeros(24))
