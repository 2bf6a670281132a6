"""Cost and height colour maps."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.viz.colors import COST_MAP, NO_COST, cost_colors, height_colors, hex_color, ramp

costs = st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=2, max_size=30)


@settings(max_examples=60, deadline=None)
@given(costs)
def test_cheapest_green_dearest_red(values):
    c = np.array(values)
    rgb = cost_colors(c)
    if c.max() > c.min():
        np.testing.assert_allclose(rgb[np.argmin(c)], COST_MAP[0])
        np.testing.assert_allclose(rgb[np.argmax(c)], COST_MAP[-1])
    else:
        np.testing.assert_allclose(rgb, np.tile(COST_MAP[0], (c.size, 1)))
    assert np.all((rgb >= 0) & (rgb <= 1))


@settings(max_examples=40, deadline=None)
@given(costs, st.sampled_from([np.nan, np.inf, -np.inf]))
def test_non_finite_costs_are_grey(values, bad):
    c = np.array(values + [bad])
    rgb = cost_colors(c)
    np.testing.assert_allclose(rgb[-1], NO_COST)
    np.testing.assert_allclose(rgb[:-1], cost_colors(c[:-1]))


def test_red_over_green_grows_with_cost():
    rgb = cost_colors(np.linspace(0, 1, 11))
    assert np.all(np.diff(rgb[:, 0] - rgb[:, 1]) > 0)
    assert rgb[0, 1] > rgb[0, 0] and rgb[-1, 0] > rgb[-1, 1]


def test_hex_color():
    assert hex_color((1, 0, 0)) == 0xFF0000
    assert hex_color((0, 0.5, 1)) == 0x0080FF
    assert hex_color((2, -1, 0)) == 0xFF0000


def test_ramp_endpoints_and_midpoint():
    anchors = np.array([[0, 0, 0], [1, 1, 1.0]])
    np.testing.assert_allclose(ramp([0, 0.5, 1, 7], anchors),
                               [[0, 0, 0], [.5, .5, .5], [1, 1, 1], [1, 1, 1]])


def test_height_colors_order_and_empty():
    rgb = height_colors(np.linspace(0, 1, 50))
    assert rgb.dtype == np.float32 and rgb.shape == (50, 3)
    assert rgb[-1].sum() > rgb[0].sum()
    assert height_colors(np.zeros(0)).shape == (0, 3)
    assert np.allclose(height_colors(np.full(5, 0.7)), height_colors(np.full(5, 0.7))[0])
