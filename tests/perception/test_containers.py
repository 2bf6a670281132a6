"""Containers: the surfaces round an open inside are one object; a gap between objects is not an
inside."""

from __future__ import annotations

import numpy as np
import pytest

from optgrasp.perception import perceive
from optgrasp.perception.containers import container_roots
from optgrasp.perception.synthetic import SceneObject, make_scene, object_label


def _ring(h: int = 40, w: int = 60, inner: float = 10.0, outer: float = 16.0):
    """A ring of object pixels split into a near half (1) and a far half (2), its inside seen."""
    r, c = np.mgrid[:h, :w]
    d = np.hypot(r - h / 2, c - w / 2)
    labels = np.where((d >= inner) & (d <= outer), np.where(r >= h / 2, 1, 2), 0)
    low = d < inner
    return labels, low


def test_the_two_halves_round_a_seen_inside_are_joined():
    labels, low = _ring()
    assert container_roots(labels, low, np.array([0.09, 0.095])) == [0, 0]


def test_an_island_inside_joins_its_container():
    labels, low = _ring()
    labels[18:22, 28:32] = 3  # the inner floor's raised middle, or a handle seen inside
    roots = container_roots(labels, low, np.array([0.09, 0.09, 0.02]))
    assert roots == [0, 0, 0]


def test_walls_of_different_heights_are_not_a_rim():
    labels, low = _ring()
    assert container_roots(labels, low, np.array([0.09, 0.14])) == [0, 1]


def test_an_inside_not_seen_is_not_looked_into():
    labels, low = _ring()
    assert container_roots(labels, np.zeros_like(low), np.array([0.09, 0.09])) == [0, 1]


def test_a_slit_between_two_objects_is_not_an_inside():
    labels = np.zeros((40, 60), dtype=np.int64)
    labels[10:30, 10:29] = 1
    labels[10:30, 32:50] = 2  # 3 pixels apart, closed at the ends by the bridging
    labels[8:11, 10:50] = 1
    labels[29:32, 10:50] = 2
    low = labels == 0
    assert container_roots(labels, low, np.array([0.1, 0.1])) == [0, 1]


@pytest.mark.parametrize("seed", [0, 1])
def test_a_pot_and_a_bowl_are_one_object_each(seed):
    objs = [SceneObject("pot", "cup", (0.18, 0.18, 0.09), 0.62, 0.08),
            SceneObject("bowl", "cup", (0.14, 0.14, 0.06), 0.80, -0.05),
            SceneObject("box", "box", (0.10, 0.06, 0.12), 0.58, -0.15)]
    scene = make_scene(objs, rng=seed)
    found = perceive(scene.cloud).objects
    assert len(found) == 3
    for k, obj in enumerate(objs):
        gt = scene.labels == object_label(k)
        best = max(found, key=lambda o, gt=gt: (o.mask(gt.shape) & gt).sum())
        # the inner floor is at the table's height: the object is its walls
        assert (best.mask(gt.shape) & gt).sum() > 0.5 * gt.sum()
        np.testing.assert_allclose(np.sort(best.extents[:2]), np.sort(obj.size[:2]), atol=0.012)
        assert best.height == pytest.approx(obj.size[2], abs=0.008)
