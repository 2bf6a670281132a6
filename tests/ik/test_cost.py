import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from optgrasp.errors import InvalidInput
from optgrasp.ik.cost import CostWeights, smooth_abs, thesis_cost, total_cost

joint_vectors = arrays(np.float64, 7, elements=st.floats(-3.0, 3.0))


@given(joint_vectors)
def test_default_cost_is_half_the_l1_norm(q):
    assert thesis_cost(q) == pytest.approx(0.5 * np.abs(q).sum(), abs=1e-12)


@given(joint_vectors, joint_vectors)
def test_weighted_cost_with_reference(q, ref):
    w = np.linspace(0.5, 2.0, 7)
    cw = CostWeights(alpha=2.0, joint=tuple(w), reference=tuple(ref))
    assert thesis_cost(q, cw) == pytest.approx(2.0 * np.sum(w * np.abs(q - ref)), abs=1e-9)
    assert thesis_cost(ref, cw) == 0.0


def test_cost_is_vectorised():
    Q = np.arange(21.0).reshape(3, 7) - 10
    out = thesis_cost(Q)
    assert out.shape == (3,)
    np.testing.assert_allclose(out, [thesis_cost(q) for q in Q])


def test_seed_term_only_with_seed():
    q, seed = np.ones(7), np.zeros(7)
    cw = CostWeights(seed_weight=3.0)
    assert total_cost(q, cw) == pytest.approx(3.5)
    assert total_cost(q, cw, seed) == pytest.approx(3.5 + 21.0)


def test_smooth_abs_is_close_to_abs():
    x = np.linspace(-1, 1, 101)
    assert np.max(np.abs(smooth_abs(x, 1e-3) - np.abs(x))) <= 1e-3


@pytest.mark.parametrize("kwargs, match", [
    (dict(alpha=-1.0), "alpha"),
    (dict(alpha=float("nan")), "alpha"),
    (dict(seed_weight=-0.1), "seed_weight"),
    (dict(joint=(1.0, -2.0)), "joint weights must be >= 0"),
    (dict(reference=(0.0, float("nan"))), "reference"),
    (dict(joint=[[1.0, 2.0]]), "joint must be a finite 1-D"),
])
def test_bad_weights_are_rejected(kwargs, match):
    with pytest.raises(InvalidInput, match=match):
        CostWeights(**kwargs)


def test_wrong_weight_count_names_the_values():
    with pytest.raises(InvalidInput, match=r"3 weights for 7 joints"):
        thesis_cost(np.zeros(7), CostWeights(joint=(1.0, 1.0, 1.0)))
    with pytest.raises(InvalidInput, match=r"2 values for 7 joints"):
        thesis_cost(np.zeros(7), CostWeights(reference=(1.0, 1.0)))
    with pytest.raises(InvalidInput, match="scalar"):
        thesis_cost(1.0)
