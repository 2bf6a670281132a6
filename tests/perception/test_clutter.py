"""Clutter: rows of touching boxes whose tops differ by less than 2 cm, a thin book on a box, and
the rules that keep touching or neighbouring objects apart (footprint steps, fragments)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from optgrasp.perception import perceive
from optgrasp.perception.fragments import merge_fragments
from optgrasp.perception.objects import _height_components, _label_links, _median3
from optgrasp.perception.synthetic import SceneObject, make_scene, object_label


def _best_iou(scene, objects, k):
    gt = scene.labels == object_label(k)
    return max(((gt & o.mask(gt.shape)).sum() / (gt | o.mask(gt.shape)).sum() for o in objects),
               default=0.0)


def test_a_row_of_touching_boxes_a_centimetre_apart_in_height_is_one_object_each():
    sizes = [(0.11, 0.065, 0.16), (0.12, 0.06, 0.17), (0.10, 0.07, 0.16), (0.115, 0.06, 0.17)]
    objs, y = [], -0.13
    for k, (L, W, H) in enumerate(sizes):  # faces touching along y, tops 1 cm apart
        objs.append(SceneObject(f"box{k}", "box", (L, W, H), 0.62, y + W / 2))
        y += W
    scene = make_scene(objs, rng=21)
    objects = perceive(scene.cloud).objects
    assert len(objects) == 4
    for k, (obj, pose) in enumerate(zip(scene.objects, scene.poses, strict=True)):
        assert _best_iou(scene, objects, k) > 0.8
        found = max(objects, key=lambda o: (o.mask(scene.labels.shape)
                                            & (scene.labels == object_label(k))).sum())
        assert np.linalg.norm(found.box_centre - pose[:3, 3]) < 0.02
        assert found.height == pytest.approx(obj.size[2], abs=0.01)


def _stack(base: SceneObject, top: SceneObject, rng: int, tol: float):
    """The scene of ``top`` on ``base`` and its two perceived objects, lower first, checked
    to be two with the right support and heights (within ``tol`` m)."""
    scene = make_scene([base, top], rng=rng)
    objects = perceive(scene.cloud).objects
    assert len(objects) == 2
    low, high = sorted(objects, key=lambda o: o.bottom)
    assert low.supported_by is None and objects[high.supported_by] is low
    assert low.height == pytest.approx(base.size[2], abs=tol)
    assert high.bottom == pytest.approx(base.size[2], abs=tol)
    assert high.height == pytest.approx(top.size[2], abs=tol)
    return scene, low, high


def test_a_thin_book_on_a_box_stands_on_it_with_its_own_height():
    base = SceneObject("box", "box", (0.20, 0.14, 0.08), 0.62, 0.0, 0.2)
    book = SceneObject("book", "box", (0.12, 0.08, 0.022), 0.62, 0.0, 0.5, z=0.75 + 0.08)
    _stack(base, book, 22, 0.008)


def _map(heights: np.ndarray, rng: np.random.Generator, noise: float = 0.001):
    occ = np.isfinite(heights)
    return occ, np.where(occ, heights + noise * rng.standard_normal(heights.shape), -np.inf)


def test_footprint_steps_separate_flat_tops_but_not_a_slope():
    rng = np.random.default_rng(0)
    tops = np.full((20, 30), 0.16)
    tops[:, 15:] = 0.168  # two touching tops 8 mm apart
    occ, hmap = _map(tops, rng)
    labels, n = _height_components(occ, hmap, 0.02, 0.006)
    # the two tops apart; the cell column beside the step (it may hold either top's edge) apart
    # from both
    assert n == 3 and labels[0, 0] != labels[0, 29]
    assert len(np.unique(labels[:, :15])) == 1 and len(np.unique(labels[:, 16:])) == 1
    slope = np.tile(0.05 + 0.007 * np.arange(30), (20, 1))  # a 7 mm rise per cell
    occ, hmap = _map(slope, rng)
    assert _height_components(occ, hmap, 0.02, 0.006)[1] == 1
    # without the step test (floor inf) the 8 mm step is bridged, as before
    occ, hmap = _map(tops, rng)
    assert _height_components(occ, hmap, 0.02)[1] == 1


def _fragments_case(gap: float, middle_low: float, middle_height: float):
    """Three groups in a row on the plane (plane coordinates), the outer two at one height."""
    W = 60
    H = 20
    pix = np.arange(H * W).reshape(H, W)
    groups = [pix[:, :20].ravel(), pix[:, 40:].ravel(), pix[:, 20:40].ravel()]
    def uv(x0, x1):
        x, y = np.meshgrid(np.linspace(x0, x1, 20), np.linspace(0, 0.06, 20))
        return np.stack([x.ravel(), y.ravel()], axis=1)
    w = 0.06
    uvs = [uv(0, w), uv(2 * w + 2 * gap, 3 * w + 2 * gap), uv(w + gap, 2 * w + gap)]
    heights = np.array([0.16, 0.16, 0.17])
    lows = np.array([0.0, 0.0, middle_low])
    middles = np.array([0.08, 0.08, middle_height])
    objects = np.ones(H * W, dtype=bool)
    table = np.zeros(H * W, dtype=bool)
    return merge_fragments(groups, (H, W), heights, uvs, objects, table, lows=lows,
                           middles=middles)


def test_an_object_standing_between_two_others_does_not_join_them():
    assert len(_fragments_case(0.0, 0.0, 0.09)) == 3


def test_the_pieces_either_side_of_an_object_lying_across_them_are_joined():
    # the middle one rests on them (its lowest points at their top): one object under it
    assert len(_fragments_case(0.0, 0.16, 0.165)) == 2


def test_the_lower_box_top_showing_round_an_upper_one_is_the_lower_ones():
    # the upper box covers most of the lower one's top; the strip of that top left in view is
    # at the upper box's bottom height, and must not widen the upper box's footprint
    base = SceneObject("base", "box", (0.148, 0.101, 0.09), 0.62, 0.05, 0.38)
    top = SceneObject("top", "box", (0.099, 0.061, 0.044), 0.62, 0.05, 0.77, z=0.75 + 0.09)
    scene, low, high = _stack(base, top, 417, 0.006)
    np.testing.assert_allclose(np.sort(high.extents[:2]), [0.061, 0.099], atol=0.012)
    assert np.linalg.norm(high.box_centre - scene.poses[1][:3, 3]) < 0.015
    below = (scene.labels == object_label(0)).reshape(-1)
    assert below[high.indices].mean() < 0.02


@pytest.mark.parametrize("seed", [0, 1])
def test_the_face_seen_under_a_box_lying_across_another_is_not_the_upper_boxs(seed):
    # a box lying across a narrow upright one (on a flat base) overhangs it toward the camera:
    # the upright box's front face, below and under the overhang, is not the upper box's
    base = SceneObject("base", "box", (0.26, 0.18, 0.06), 0.62, 0.0)
    upright = SceneObject("upright", "box", (0.06, 0.16, 0.15), 0.66, 0.0, z=0.81)
    across = SceneObject("across", "box", (0.20, 0.12, 0.05), 0.64, 0.0, 0.1, z=0.96)
    scene = make_scene([base, upright, across], rng=seed)
    objects = perceive(scene.cloud).objects
    top = scene.labels == object_label(2)
    found = max(objects, key=lambda o: (o.mask(top.shape) & top).sum())
    mask = found.mask(top.shape)
    assert (mask & top).sum() / (mask | top).sum() > 0.95
    assert (mask & (scene.labels == object_label(1))).sum() < 0.05 * mask.sum()


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(1, 25), st.integers(1, 25))
def test_linked_cells_are_labelled_as_the_graph_of_their_links(seed, rows, cols):
    rng = np.random.default_rng(seed)
    occ = rng.random((rows, cols)) < rng.uniform(0.2, 0.95)
    across = occ[:, :-1] & occ[:, 1:] & (rng.random((rows, cols - 1)) < 0.7)
    down = occ[:-1] & occ[1:] & (rng.random((rows - 1, cols)) < 0.7)
    node = np.full((rows, cols), -1)
    node[occ] = np.arange(int(occ.sum()))
    src = np.concatenate([node[:, :-1][across], node[:-1][down]])
    dst = np.concatenate([node[:, 1:][across], node[1:][down]])
    n = int(occ.sum())
    count, comp = connected_components(coo_matrix((np.ones(src.size), (src, dst)), shape=(n, n)),
                                       directed=False)
    expected = np.zeros((rows, cols), dtype=np.int64)
    expected[occ] = comp + 1
    labels, found = _label_links(occ, across, down)
    assert found == count
    assert np.array_equal(labels, expected)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(1, 40), st.integers(1, 40))
def test_the_median_of_nine_is_ndimages_median_filter(seed, rows, cols):
    rng = np.random.default_rng(seed)
    a = np.round(rng.normal(size=(rows, cols)), 1)  # ties
    a[rng.random(a.shape) < 0.2] = -np.inf
    assert np.array_equal(_median3(a), ndimage.median_filter(a, size=3, mode="nearest"))
