"""Containers: the surfaces round an open inside are one object; a gap between objects is not an
inside."""

from __future__ import annotations

import numpy as np
import pytest

from optgrasp.perception import perceive
from optgrasp.perception.containers import circle_fit, container_roots, one_cylinder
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


def _arc(c, r, a0, a1, n=200, noise=0.0015, seed=0):
    a = np.linspace(a0, a1, n)
    rng = np.random.default_rng(seed)
    rr = r + noise * rng.standard_normal(n)
    return np.stack([c[0] + rr * np.cos(a), c[1] + rr * np.sin(a)], axis=1)


def test_circle_fit_recovers_a_noisy_arc():
    c, r, rms = circle_fit(_arc((0.6, 0.1), 0.035, 0.3, 2.5))
    np.testing.assert_allclose(c, [0.6, 0.1], atol=0.003)
    assert r == pytest.approx(0.035, abs=0.003) and rms < 0.002


def test_the_front_outside_and_the_back_inside_of_a_cup_are_one_cylinder():
    front = _arc((0.6, 0.0), 0.040, np.pi / 2, 3 * np.pi / 2)  # outer wall, toward the camera
    back = _arc((0.6, 0.0), 0.036, -np.pi / 2 + 0.3, np.pi / 2 - 0.3, seed=1)  # inner wall
    assert one_cylinder(front, back)


def test_two_cans_side_by_side_or_two_box_faces_are_not_one_cylinder():
    a = _arc((0.6, 0.0), 0.035, np.pi / 2, 3 * np.pi / 2)
    b = _arc((0.6, 0.07), 0.035, np.pi / 2, 3 * np.pi / 2, seed=1)
    assert not one_cylinder(a, b)
    t = np.linspace(0, 0.08, 100)[:, None]
    face1 = np.array([0.6, 0.0]) + t * [0.0, 1.0]
    face2 = np.array([0.6, 0.0]) + t * [1.0, 0.0]  # a box's corner: two faces at 90 deg
    assert not one_cylinder(face1, face2)
    # one arc alone (a third of a can) does not go round far enough to say
    assert not one_cylinder(_arc((0.6, 0.0), 0.035, 0.0, 1.0), _arc((0.6, 0.0), 0.035, 1.0, 2.0))


@pytest.mark.parametrize("seed", [0, 1])
def test_a_deep_cup_whose_floor_is_hidden_is_one_object(seed):
    cup = SceneObject("cup", "cup", (0.08, 0.08, 0.10), 0.60, -0.15)
    scene = make_scene([cup, SceneObject("box", "box", (0.10, 0.06, 0.12), 0.62, 0.05)],
                       rng=seed)
    found = perceive(scene.cloud).objects
    assert len(found) == 2
    gt = scene.labels == object_label(0)
    best = max(found, key=lambda o: (o.mask(gt.shape) & gt).sum())
    assert (best.mask(gt.shape) & gt).sum() / (best.mask(gt.shape) | gt).sum() > 0.85
    assert best.shape == "cylinder" and best.radius == pytest.approx(0.04, abs=0.005)
