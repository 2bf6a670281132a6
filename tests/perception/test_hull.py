"""2-D hulls: the prefilter keeps every vertex, the hull matches Qhull's on all the points, and the
lattice test of a hull is exact."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull, QhullError

from optgrasp.perception.hull import candidates, convex_hull, hull_pixels

_SEEDS = st.integers(0, 2**31 - 1)


def _cloud(seed: int, n: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    kind = seed % 3
    if kind == 0:  # a filled rectangle, rotated
        uv = rng.random((n, 2)) * [0.3, 0.1]
    elif kind == 1:  # a disc
        r, a = np.sqrt(rng.random(n)) * 0.05, rng.random(n) * 2 * np.pi
        uv = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
    else:  # pixels of an image blob, with many ties on the lattice
        uv = np.round(rng.random((n, 2)) * [120, 80])
    c, s = np.cos(seed % 7), np.sin(seed % 7)
    return uv @ np.array([[c, s], [-s, c]]) + rng.normal(0, 1, 2)


@settings(max_examples=60, deadline=None)
@given(_SEEDS, st.integers(3, 3000))
def test_the_prefilter_keeps_every_vertex_of_the_hull(seed, n):
    uv = _cloud(seed, n)
    try:
        ref = ConvexHull(uv)
    except QhullError:
        return
    kept = {tuple(p) for p in candidates(uv).tolist()}
    assert {tuple(p) for p in uv[ref.vertices].tolist()} <= kept


@settings(max_examples=60, deadline=None)
@given(_SEEDS, st.integers(3, 3000))
def test_the_hull_is_qhulls_on_all_the_points(seed, n):
    uv = _cloud(seed, n)
    try:
        ref = ConvexHull(uv)
    except QhullError:
        with pytest.raises(QhullError):
            convex_hull(uv)
        return
    hull = convex_hull(uv)
    assert {tuple(p) for p in hull.vertices.tolist()} == {tuple(p) for p in
                                                          uv[ref.vertices].tolist()}
    assert hull.area == pytest.approx(ref.volume, rel=1e-12)
    assert hull.perimeter == pytest.approx(ref.area, rel=1e-12)
    # counter-clockwise: positive signed area
    v = hull.vertices
    assert np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]) > 0


def test_the_prefilter_sets_aside_the_inside_of_a_dense_footprint():
    uv = _cloud(0, 5000)
    assert candidates(uv).shape[0] < 500


def test_collinear_points_span_no_area():
    uv = np.stack([np.linspace(0, 1, 300), np.linspace(0, 2, 300)], axis=1)
    with pytest.raises(QhullError):
        convex_hull(uv)


@settings(max_examples=60, deadline=None)
@given(_SEEDS, st.integers(3, 80), st.sampled_from([0.0, 0.5, 1.0]))
def test_the_lattice_pixels_are_exactly_those_within_every_edge(seed, n, margin):
    rng = np.random.default_rng(seed)
    rc = np.round(rng.random((n, 2)) * rng.integers(4, 200, 2)) + rng.integers(0, 40, 2)
    if seed % 2:
        rc = np.round(rc / 2) * 2  # vertices on the tested lattice: pixels on the edges
    try:
        eq = ConvexHull(rc).equations
    except QhullError:
        return
    r0, c0 = rc.min(axis=0).astype(int)
    r1, c1 = rc.max(axis=0).astype(int)
    rr, cc = np.mgrid[r0:r1 + 1:2, c0:c1 + 1:2]
    direct = (rr[..., None] * eq[:, 0] + cc[..., None] * eq[:, 1] + eq[:, 2] <= margin).all(-1)
    assert np.array_equal(hull_pixels(eq, rr[:, 0], cc[0], margin), direct)
