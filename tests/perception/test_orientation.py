"""Object features: oriented box, height, PCA axes, the thesis' grasp angles."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.errors import InvalidInput
from optgrasp.perception import perceive
from optgrasp.perception.orientation import (
    describe,
    min_area_rectangle,
    pca_axes,
    plane_basis,
    thesis_axis_angle,
    thesis_grasp_angles,
    top_height,
)
from optgrasp.perception.synthetic import make_scene, place


def yaw_error_deg(a, b):
    d = (a - b) % np.pi
    return float(np.degrees(min(d, np.pi - d)))


BOXES = ["cereal box", "juice box", "game controller", "chocolate bar", "book", "paper bag"]


@pytest.fixture(scope="module")
def measured():
    """Each box at 0, 45 and 90 deg, with sensor noise: (name, yaw, scene, detected object)."""
    out = []
    for i, name in enumerate(BOXES):
        for yaw in (0.0, np.pi / 4, np.pi / 2):
            scene = make_scene([place(name, 0.6, -0.05, yaw)], rng=10 * i + int(yaw * 4))
            objects = perceive(scene.cloud).objects
            assert len(objects) == 1, (name, yaw, len(objects))
            out.append((name, yaw, scene, objects[0]))
    return out


def test_orientation_error_below_3_degrees(measured):
    for name, yaw, _, obj in measured:
        assert yaw_error_deg(obj.yaw, yaw) < 3.0, (name, np.degrees(yaw), np.degrees(obj.yaw))


def test_height_error_below_5_mm(measured):
    for name, yaw, scene, obj in measured:
        assert abs(obj.height - scene.objects[0].size[2]) < 0.005, (name, yaw, obj.height)


def test_box_centre_error_below_1_cm(measured):
    for name, yaw, scene, obj in measured:
        err = np.linalg.norm(obj.box_centre - scene.poses[0][:3, 3])
        assert err < 0.01, (name, yaw, err)
        assert obj.shape == "box"


def test_box_centre_beats_the_centroid_on_a_tall_box(measured):
    for name, _yaw, scene, obj in measured:
        if name == "cereal box":
            truth = scene.poses[0][:3, 3]
            assert np.linalg.norm(obj.box_centre - truth) < np.linalg.norm(obj.centroid - truth)


def test_extents_and_object_frame(measured):
    for _name, _yaw, scene, obj in measured:
        L, W, H = scene.objects[0].size
        np.testing.assert_allclose(obj.extents, [L, W, H], atol=0.008)
        R = obj.frame[:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
        assert np.linalg.det(R) == pytest.approx(1.0)
        np.testing.assert_allclose(R[:, 2], [0, 0, 1], atol=0.01)
        np.testing.assert_allclose(obj.frame[:3, 3], obj.box_centre)
        assert obj.footprint.shape == (4, 3)


def test_cylinder_hint():
    scene = make_scene([place("milk drink", 0.6, 0.0)], rng=4)
    (obj,) = perceive(scene.cloud).objects
    assert obj.shape == "cylinder"
    assert obj.radius == pytest.approx(0.0325, abs=0.004)
    assert abs(obj.height - 0.09) < 0.005


@settings(max_examples=40, deadline=None)
@given(
    length=st.floats(0.05, 0.4), ratio=st.floats(0.2, 0.8), angle=st.floats(-np.pi, np.pi),
    cx=st.floats(-1, 1), cy=st.floats(-1, 1), seed=st.integers(0, 2**16),
)
def test_min_area_rectangle_recovers_random_rectangles(length, ratio, angle, cx, cy, seed):
    rng = np.random.default_rng(seed)
    width = ratio * length
    local = rng.uniform([-length / 2, -width / 2], [length / 2, width / 2], (3000, 2))
    R = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    rect = min_area_rectangle(local @ R.T + [cx, cy])
    assert yaw_error_deg(rect.angle, angle) < 1.0
    assert rect.length == pytest.approx(length, rel=0.03)
    assert rect.width == pytest.approx(width, rel=0.05)
    np.testing.assert_allclose(rect.centre, [cx, cy], atol=0.01 * length)
    assert -np.pi <= rect.angle <= np.pi


def test_min_area_rectangle_of_collinear_points():
    pts = np.c_[np.linspace(0, 1, 50), np.linspace(0, 1, 50)]
    rect = min_area_rectangle(pts)
    assert rect.width == pytest.approx(0.0, abs=1e-9)
    assert yaw_error_deg(rect.angle, np.pi / 4) < 1e-6


def test_top_height_is_unbiased_on_a_noisy_top_face():
    rng = np.random.default_rng(0)
    top = 0.2 + rng.normal(0, 0.003, 4000)
    sides = rng.uniform(0, 0.2, 3000)
    assert top_height(np.r_[top, sides]) == pytest.approx(0.2, abs=0.0015)
    assert top_height(rng.uniform(0, 0.1, 5000)) == pytest.approx(0.1, abs=0.004)


def test_pca_axes_follow_the_spread():
    rng = np.random.default_rng(1)
    pts = rng.normal(size=(20000, 3)) * [0.3, 0.1, 0.02]
    axes, eig = pca_axes(pts)
    np.testing.assert_allclose(np.abs(axes[0]) / np.linalg.norm(axes[0]), [1, 0, 0], atol=0.01)
    np.testing.assert_allclose(np.linalg.norm(axes, axis=1), [0.3, 0.1, 0.02], rtol=0.03)
    assert eig[0] >= eig[1] >= eig[2]


def test_thesis_grasp_angles_tall_and_lying():
    c, s = math.cos(0.3), math.sin(0.3)
    tall = np.array([[0, 0, 0.1], [0.05 * c, 0.05 * s, 0], [-0.02 * s, 0.02 * c, 0]])
    g = thesis_grasp_angles(tall)
    assert g.tall and g.roll == 0.0 and g.pitch == pytest.approx(-np.pi / 2)
    assert g.yaw == pytest.approx(math.atan(c / -s))
    lying = np.array([[0.1 * c, 0.1 * s, 0], [-0.05 * s, 0.05 * c, 0], [0, 0, 0.01]])
    g = thesis_grasp_angles(lying[[2, 0, 1]])  # the order of the rows does not matter
    assert not g.tall and g.pitch == 0.0 and g.yaw == 0.0
    # the 3-D minor axis is vertical: the angle is the in-plane minor's, (-sin 0.3, cos 0.3)
    assert g.roll == pytest.approx(0.3 - math.pi / 2)


def _mod_pi(a: float) -> float:
    return (a + math.pi / 2) % math.pi - math.pi / 2


def _box_axes(yaw: float, size, lean: float = 0.0) -> np.ndarray:
    """PCA-like rows of a box of ``size`` (x, y, z) turned by ``yaw``; ``lean`` tips the
    vertical axis toward x by that much (the visible-side bias of a real cloud)."""
    c, s = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, -s, lean], [s, c, 0.0], [-lean * c, lean * s, 1.0]])
    return (R * (np.asarray(size) / math.sqrt(12.0))).T


@settings(max_examples=40, deadline=None)
@given(yaw=st.floats(-math.pi, math.pi, allow_subnormal=False),
       lean=st.floats(-0.05, 0.05, allow_subnormal=False))
def test_thesis_angle_of_a_flat_object_is_its_narrow_side_not_the_vertical_axis(yaw, lean):
    g = thesis_grasp_angles(_box_axes(yaw, (0.16, 0.06, 0.021), lean))   # a flat chocolate bar
    assert not g.tall
    # roll = direction of the in-plane minor axis (the box's y) = the major axis against y
    assert _mod_pi(g.roll - (yaw + math.pi / 2)) == pytest.approx(0.0, abs=1e-9)


@settings(max_examples=40, deadline=None)
@given(yaw=st.floats(-math.pi, math.pi, allow_subnormal=False))
def test_thesis_angle_of_an_object_on_edge_and_of_a_tall_one_is_the_minor_axis(yaw):
    g = thesis_grasp_angles(_box_axes(yaw, (0.16, 0.021, 0.06)))   # on edge: minor horizontal
    assert not g.tall and _mod_pi(g.roll - (yaw + math.pi / 2)) == pytest.approx(0.0, abs=1e-9)
    g = thesis_grasp_angles(_box_axes(yaw, (0.19, 0.07, 0.24)))    # a standing cereal box
    assert g.tall and g.roll == 0.0 and g.pitch == pytest.approx(-math.pi / 2)
    assert _mod_pi(g.yaw - (yaw + math.pi / 2)) == pytest.approx(0.0, abs=1e-9)


def test_thesis_axis_angle_is_folded_into_0_pi():
    for ang in (0.1, 1.0, 2.0, 3.0):
        axis = np.array([math.cos(ang), math.sin(ang), 0.0]) * 0.1
        axes = np.array([axis, [0, 0, 0.05], [-axis[1] / 5, axis[0] / 5, 0]])
        expected = (ang - np.pi / 2) % np.pi
        assert thesis_axis_angle(axes) == pytest.approx(expected)


def test_plane_basis_is_right_handed():
    for n in ([0, 0, 1.0], [1.0, 0, 0], [0.3, -0.8, 0.52]):
        n = np.asarray(n) / np.linalg.norm(n)
        e1, e2 = plane_basis(n)
        assert np.linalg.det(np.c_[e1, e2, n]) == pytest.approx(1.0)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: min_area_rectangle(np.zeros((2, 2))), r"\(M >= 3, 2\) points, got shape \(2, 2\)"),
        (lambda: pca_axes(np.zeros((5, 2))), r"got shape \(5, 2\)"),
        (lambda: thesis_grasp_angles(np.zeros((2, 3))), r"\(3, 3\) array"),
        (lambda: thesis_grasp_angles(np.full((3, 3), np.nan)), "finite"),
        (lambda: thesis_grasp_angles(np.diag([0.1, 0.05, 0.0])), r"non-zero vectors.*0\.0"),
        (lambda: top_height(np.array([])), "at least one height"),
        (lambda: describe(np.zeros((2, 3)), np.array([0, 0, 1.0]), 0.0), r"\(n >= 3, 3\)"),
    ],
)
def test_bad_inputs(call, match):
    with pytest.raises(InvalidInput, match=match):
        call()
