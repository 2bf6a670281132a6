import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.errors import InvalidInput
from optgrasp.grasp.gripper import JUSTINA_GRIPPER, Gripper


def test_justina_defaults_follow_the_robot_description():
    g = JUSTINA_GRIPPER
    # fingertips 0.175 m and the tool point 0.165 m beyond the wrist centre; pivots at 0.085 m
    assert g.tip_offset == pytest.approx(0.01)
    assert g.reach == pytest.approx(0.08)
    assert g.widest(0.003) == pytest.approx(g.max_opening - 0.006)
    assert g.max_opening == pytest.approx(0.10) and g.finger_length == pytest.approx(0.09)


def test_hand_points_are_the_corners_of_fingers_and_palm():
    g = JUSTINA_GRIPPER
    pts = g.hand_points()
    assert pts.shape == (24, 3)
    palm = pts[:8]
    assert np.all(palm[:, 2] <= -g.reach + 1e-12)
    fingers = pts[8:]
    assert np.max(fingers[:, 2]) == pytest.approx(g.tip_offset)
    inner = np.min(np.abs(fingers[:, 1]))
    assert inner == pytest.approx(g.max_opening / 2)


@settings(max_examples=40, deadline=None)
@given(st.floats(0.03, 0.2), st.floats(0.03, 0.15), st.floats(0.0, 0.02))
def test_finger_boxes_open_to_the_opening(opening, length, tip):
    g = Gripper(max_opening=opening, base_opening=min(opening, 0.078), finger_length=length,
                tip_offset=min(tip, length / 2))
    for (c, h), sign in zip(g.finger_boxes(), (1, -1), strict=True):
        assert sign * (c[1] - sign * h[1]) == pytest.approx(opening / 2)
        assert c[2] + h[2] == pytest.approx(g.tip_offset)


@pytest.mark.parametrize("kwargs, match", [
    ({"finger_length": -0.09}, r"Gripper.finger_length must be >= 0 m, got -0.09"),
    ({"max_opening": 0.0}, r"Gripper.max_opening must be > 0 m"),
    ({"max_lever": 0.0}, r"Gripper.max_lever must be > 0 m, got 0.0"),
    ({"palm_depth": math.nan}, r"Gripper.palm_depth must be a finite number"),
    ({"table_clearance": True}, r"Gripper.table_clearance must be a finite number"),
    ({"finger_clearance": 0.05}, r"finger_clearance 0.05 m per side leaves no opening of "
                                 r"max_opening 0.1 m"),
    ({"tip_offset": 0.1}, r"tip_offset 0.1 m must be below finger_length"),
])
def test_bad_gripper_sizes_are_named(kwargs, match):
    with pytest.raises(InvalidInput, match=match):
        Gripper(**kwargs)


def test_from_dict_rejects_unknown_keys():
    assert Gripper.from_dict({"max_opening": 0.12}).max_opening == 0.12
    with pytest.raises(InvalidInput,
                       match=r"problem.toml \[gripper\]: unknown key\(s\) \['fingers'\]"):
        Gripper.from_dict({"fingers": 2}, where="problem.toml [gripper]")


def test_the_fingers_narrow_toward_their_pivots():
    g = Gripper()
    assert g.depth_limit(0.05) == pytest.approx(g.reach - g.palm_clearance)  # palm-limited
    # a 75 mm box needs 81 mm of gap: 3/22 of the way from the pivots to the tips
    assert g.depth_limit(0.075) == pytest.approx(g.reach - g.finger_length * 3 / 22)
    assert g.depth_limit(0.095) == -math.inf < 0 < g.depth_limit(0.09)  # 101 mm > 100 mm
    parallel = Gripper(base_opening=0.10)
    assert parallel.depth_limit(0.089) == pytest.approx(parallel.reach - parallel.palm_clearance)
    assert parallel.depth_limit(0.095) == -math.inf
    with pytest.raises(InvalidInput, match="Gripper.base_opening 0.12 m is wider than "
                                           "max_opening 0.1 m"):
        Gripper(base_opening=0.12)


def test_side_floor_is_the_larger_of_the_mechanical_floor_and_the_width_sigmas():
    g = Gripper(finger_clearance=0.003, clearance_sigmas=3.0)
    assert g.side_floor(0.0) == 0.003
    assert g.side_floor(0.001) == 0.003                     # 1.5 mm < 3 mm
    assert g.side_floor(0.004) == pytest.approx(0.006)      # 3 sigmas of the half-width
    for bad in (-0.001, math.nan, math.inf):
        with pytest.raises(InvalidInput, match=r"width_sigma must be a finite length >= 0 m"):
            g.side_floor(bad)


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 0.1), st.floats(-0.02, 0.1))
def test_side_clearance_lies_between_the_tips_and_the_pivots_gap(width, depth):
    g = JUSTINA_GRIPPER
    c = g.side_clearance(width, depth)
    assert 0.5 * (g.base_opening - width) - 1e-12 <= c <= 0.5 * (g.max_opening - width) + 1e-12
    assert g.side_clearance(width, depth + 0.001) <= c + 1e-12     # deeper is narrower


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 0.095), st.floats(0.001, 0.01))
def test_depth_limit_leaves_the_clearance_floor(width, floor):
    g = JUSTINA_GRIPPER
    lim = g.depth_limit(width, floor)
    if not math.isfinite(lim):
        assert width + 2 * floor > g.max_opening
        return
    assert g.side_clearance(width, lim) >= floor - 1e-12
    if lim < g.reach - g.palm_clearance - 1e-12:         # the fingers, not the palm, limit
        assert g.side_clearance(width, lim) == pytest.approx(floor, abs=1e-12)
