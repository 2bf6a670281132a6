"""Percentiles of many arrays at once: numpy's linear interpolation, exactly, for one or several
percentiles."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.perception.support import percentiles


def _reference(v: np.ndarray, q: float) -> float:
    s = np.sort(v.astype(float))
    pos = (s.size - 1) * q / 100.0
    lo = int(np.floor(pos))
    hi = min(lo + 1, s.size - 1)
    return s[lo] * (1 - (pos - lo)) + s[hi] * (pos - lo)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.lists(st.integers(1, 500), min_size=1, max_size=6))
def test_each_array_gets_its_own_percentiles(seed, sizes):
    rng = np.random.default_rng(seed)
    values = [rng.normal(size=n).astype(np.float32 if seed % 2 else np.float64) for n in sizes]
    qs = (2.0, 50.0, 98.0, 0.0, 100.0)
    both = percentiles(values, qs)
    assert both.shape == (len(qs), len(values))
    for i, q in enumerate(qs):
        one = percentiles(values, q)
        assert one.shape == (len(values),)
        assert np.array_equal(one, both[i])
        assert np.array_equal(one, [_reference(v, q) for v in values])
        np.testing.assert_allclose(one, [np.percentile(v.astype(float), q) for v in values],
                                   rtol=0, atol=1e-12)


def test_no_arrays_give_no_percentiles():
    assert percentiles([], 50.0).shape == (0,)


def test_an_empty_array_has_no_percentile():
    with pytest.raises(ValueError, match="percentiles of an empty array"):
        percentiles([np.ones(3), np.zeros(0)], 50.0)
