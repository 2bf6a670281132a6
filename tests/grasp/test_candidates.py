import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.errors import InvalidInput
from optgrasp.grasp import candidates as cand
from optgrasp.grasp.checks import check_hand
from optgrasp.grasp.gripper import JUSTINA_GRIPPER
from optgrasp.grasp.target import box_target
from optgrasp.grasp.warmstart import offset_poses
from optgrasp.perception.synthetic import CATALOGUE


def _target(size, yaw=0.3, shape="box", make_box_pose=None):
    T = make_box_pose(0.4, -0.2, yaw, size[2])
    return T, box_target(T, size, shape, 0.75)


@settings(max_examples=60, deadline=None)
@given(L=st.floats(0.02, 0.25), w_frac=st.floats(0.1, 1.0), H=st.floats(0.012, 0.3),
       yaw=st.floats(-math.pi, math.pi), cyl=st.booleans(),
       frac=st.lists(st.floats(0.0, 1.0), min_size=4, max_size=4))
def test_every_grasp_inside_the_bounds_passes_the_geometric_checks(L, w_frac, H, yaw, cyl, frac,
                                                                  make_box_pose):
    size = (L, L, H) if cyl else (L, max(0.01, w_frac * L), H)
    T, target = _target(size, yaw, "cylinder" if cyl else "box", make_box_pose)
    vs, rejected = cand.variants(target, JUSTINA_GRIPPER)
    assert {r.label for r in rejected}.isdisjoint({v.label for v in vs})
    for v in vs:
        theta = v.lower + np.asarray(frac) * (v.upper - v.lower)
        G = cand.grasp_pose(target, v.family, theta, v.flipped)
        P, _ = offset_poses(target, G, 0.08, 0.10)
        assert check_hand(G, P, T, size, JUSTINA_GRIPPER,
                          shape="cylinder" if cyl else "box") == [], (v.label, theta)


def test_local_pose_axes(make_box_pose):
    top = cand.local_pose("top", (0.0, 0.0, 0.0, 0.0))
    np.testing.assert_allclose(top[:3, 2], [0, 0, -1], atol=1e-12)     # approach down
    np.testing.assert_allclose(top[:3, 1], [0, 1, 0], atol=1e-12)      # closing across y
    side = cand.local_pose("side", (0.5, 0.2, 0.01, 0.02))
    assert side[2, 2] == pytest.approx(-math.sin(0.2))                 # tilted down by alpha
    np.testing.assert_allclose(side[:3, 1], [-math.sin(0.5), math.cos(0.5), 0], atol=1e-12)
    up = cand.local_pose("side", (0.5, 0.2, 0.01, 0.02), flipped=True)
    np.testing.assert_allclose(up[:3, 2], side[:3, 2], atol=1e-12)     # same approach
    np.testing.assert_allclose(up[:3, :2], -side[:3, :2], atol=1e-12)  # palm turned over
    for T in (top, side, up):
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
        assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)


def test_flat_bar_only_from_above_and_wide_book_not_at_all(make_box_pose):
    _, bar = _target(CATALOGUE["chocolate bar"].size, make_box_pose=make_box_pose)
    vs, rej = cand.variants(bar, JUSTINA_GRIPPER)
    assert vs and {v.family for v in vs} == {"top"}
    assert any("too low for a side grasp" in r.reason for r in rej)
    top = [v for v in vs if v.label == "top@0"][0]
    # the grasp point sits low enough to hold the bar and high enough for the fingertips
    assert top.lower[3] >= JUSTINA_GRIPPER.table_clearance + JUSTINA_GRIPPER.tip_offset - 0.0105
    _, book = _target((0.23, 0.16, 0.03), make_box_pose=make_box_pose)  # a large book
    vs, rej = cand.variants(book, JUSTINA_GRIPPER)
    assert vs == [] and all(r.reason.startswith("too wide") for r in rej)


def test_symmetries_box_flips_and_cylinder_sectors(make_box_pose):
    _, juice = _target((0.075, 0.06, 0.135), make_box_pose=make_box_pose)
    labels = {v.label for v in cand.variants(juice, JUSTINA_GRIPPER)[0]}
    assert {"top@0", "top@pi", "top@+pi/2", "top@-pi/2", "side@0", "side@0/up"} <= labels
    _, milk = _target((0.065, 0.065, 0.09), shape="cylinder", make_box_pose=make_box_pose)
    vs, _ = cand.variants(milk, JUSTINA_GRIPPER, families=("top",), cylinder_sectors=4)
    assert len(vs) == 4
    spans = sorted((v.lower[0], v.upper[0]) for v in vs)
    assert spans[0][0] == pytest.approx(-math.pi / 4 - math.pi / 2)
    for (_, hi), (lo, _) in zip(spans, spans[1:], strict=False):
        assert hi == pytest.approx(lo)                                  # sectors tile the circle


def test_object_margin_keeps_the_palm_further_from_the_object(make_box_pose):
    _, bar = _target((0.16, 0.03, 0.10), make_box_pose=make_box_pose)
    a = [v for v in cand.variants(bar, JUSTINA_GRIPPER, families=("side",))[0]
         if v.label == "side@0"][0]
    b = [v for v in cand.variants(bar, JUSTINA_GRIPPER, families=("side",),
                                  object_margin=0.01)[0] if v.label == "side@0"][0]
    # the grasp point goes 10 mm less deep (more at a tilt, where depth is along the approach)
    assert a.upper[2] - 0.01 / math.cos(math.radians(30)) - 1e-9 <= b.upper[2]
    assert b.upper[2] <= a.upper[2] - 0.01 + 1e-9


def test_yaw_range_shrinks_to_keep_the_width(make_box_pose):
    _, box = _target((0.2, 0.075, 0.1), make_box_pose=make_box_pose)
    v = [v for v in cand.variants(box, JUSTINA_GRIPPER, families=("top",))[0]
         if v.label == "top@0"][0]
    d = v.upper[0]
    assert 0.0 <= d < 0.15
    usable = JUSTINA_GRIPPER.widest(JUSTINA_GRIPPER.side_floor(box.width_sigma))
    assert 0.2 * math.sin(d) + 0.075 * math.cos(d) <= usable + 1e-12


@pytest.mark.parametrize("kwargs, match", [
    ({"families": ("top", "pinch")}, r"unknown grasp family 'pinch'"),
    ({"families": ()}, r"at least one grasp family"),
    ({"max_tilt": 2.0}, r"max_tilt must be in \[0, pi/2\) rad, got 2.0"),
    ({"yaw_tolerance": -0.1}, r"yaw_tolerance must be in \[0, pi/4\] rad, got -0.1"),
    ({"cylinder_sectors": 0}, r"cylinder_sectors must be an integer >= 1, got 0"),
    ({"object_margin": -0.01}, r"object_margin must be a finite length >= 0 m, got -0.01"),
])
def test_bad_variant_settings(kwargs, match, make_box_pose):
    _, box = _target((0.09, 0.06, 0.135), make_box_pose=make_box_pose)
    with pytest.raises(InvalidInput, match=match):
        cand.variants(box, JUSTINA_GRIPPER, **kwargs)


def test_side_grasp_of_a_tall_long_box_is_not_held_at_its_very_end():
    # tilting the approach of a 24 cm high box brings the palm to its top edge: over the
    # full tilt range the grasp point could only go 4 mm past the box's end
    T = np.eye(4)
    T[:3, 3] = (0.4, -0.2, 0.87)
    target = box_target(T, (0.19, 0.07, 0.24), "box", 0.75)
    # (the yaw range variants() gives it: turning it widens the box across the fingers)
    level = cand._bounds(target, JUSTINA_GRIPPER, "side", 0.0, 0.01, (0.0, 0.0), 0.01)
    tilted = cand._bounds(target, JUSTINA_GRIPPER, "side", 0.0, 0.01, (0.0, math.radians(15)),
                          0.01)
    assert tilted == "held too far from its centre: the palm stops the fingers 89 mm from it " \
                     "along the approach (max_lever 40 mm)"
    loose = dataclasses.replace(JUSTINA_GRIPPER, max_lever=0.2)
    tilted = cand._bounds(target, loose, "side", 0.0, 0.01, (0.0, math.radians(10)), 0.01)
    assert tilted[1][2] < level[1][2] - 0.03
    vs, _ = cand.variants(target, JUSTINA_GRIPPER, families=("side",), object_margin=0.01)
    assert vs
    for v in vs:
        assert v.upper[2] >= level[1][2] - 0.01
        # that deep, the fingertips go 70 mm past the end face: the pre-grasp backs off more
        depth = v.upper[2] + 0.095 + JUSTINA_GRIPPER.tip_offset
        assert v.finger_depth == pytest.approx(depth, abs=1e-6)
        assert v.backoff(0.08, 0.02) == pytest.approx(depth + 0.02) and depth + 0.02 > 0.08
    # a low box keeps its tilt: tilting costs it no depth
    T[:3, 3] = (0.4, -0.2, 0.80)
    low = box_target(T, (0.09, 0.06, 0.10), "box", 0.75)
    assert any(v.upper[1] > 0.1 for v in cand.variants(low, JUSTINA_GRIPPER, families=("side",))[0])


def test_top_grasp_stays_within_the_lever_of_the_centre(make_box_pose):
    _, book = _target((0.20, 0.075, 0.03), make_box_pose=make_box_pose)
    for v in cand.variants(book, JUSTINA_GRIPPER, families=("top",))[0]:
        assert v.lower[2] == pytest.approx(-JUSTINA_GRIPPER.max_lever)
        assert v.upper[2] == pytest.approx(JUSTINA_GRIPPER.max_lever)
    loose = dataclasses.replace(JUSTINA_GRIPPER, max_lever=0.5)
    v = [v for v in cand.variants(book, loose, families=("top",))[0] if v.label == "top@0"][0]
    assert v.upper[2] == pytest.approx(0.10 - JUSTINA_GRIPPER.finger_width / 2)
