"""Column-wise reductions of thin arrays against numpy's own along the first axis."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from optgrasp.perception.columns import col_max, col_mean, col_min, col_ptp, in_box, take_rows

_THIN = arrays(np.float64, st.tuples(st.integers(1, 200), st.integers(1, 4)),
               elements=st.floats(-1e3, 1e3, allow_nan=False))


@settings(max_examples=80, deadline=None)
@given(_THIN)
def test_columns_match_the_first_axis_reductions(a):
    assert np.array_equal(col_min(a), a.min(axis=0))
    assert np.array_equal(col_max(a), a.max(axis=0))
    assert np.array_equal(col_ptp(a), np.ptp(a, axis=0))
    np.testing.assert_allclose(col_mean(a), a.mean(axis=0), rtol=1e-12, atol=1e-9)


@settings(max_examples=80, deadline=None)
@given(_THIN, st.floats(-500, 500), st.floats(0, 500))
def test_in_box_includes_its_bounds(a, lo, width):
    low = np.full(a.shape[1], lo)
    high = low + width
    assert np.array_equal(in_box(a, low, high), np.all((a >= low) & (a <= high), axis=1))
    assert in_box(np.array([[lo] * a.shape[1]]), low, high)[0]


def test_the_mean_of_float32_points_is_taken_in_float64():
    a = np.full((1000, 3), 0.1, dtype=np.float32)
    m = col_mean(a)
    assert m.dtype == np.float64
    assert m == pytest.approx(np.float64(np.float32(0.1)), rel=1e-12)


@settings(max_examples=60, deadline=None)
@given(_THIN, st.integers(0, 2**31 - 1))
def test_take_rows_is_indexing_by_integers_or_a_mask(a, seed):
    rng = np.random.default_rng(seed)
    mask = rng.random(a.shape[0]) < 0.5
    idx = rng.integers(0, a.shape[0], int(rng.integers(0, 50)))
    assert np.array_equal(take_rows(a, mask), a[mask])
    assert np.array_equal(take_rows(a, idx), a[idx])
    assert np.array_equal(take_rows(a[:, 0], idx), a[idx, 0])
