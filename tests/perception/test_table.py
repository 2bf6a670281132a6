"""The robot's table prior: the table among the floor, walls and other horizontal planes."""

from __future__ import annotations

import numpy as np
import pytest

from optgrasp.errors import InvalidInput, NoTableFound
from optgrasp.perception import perceive
from optgrasp.perception.synthetic import SceneObject, Table, head_camera_pose, make_scene, place
from optgrasp.perception.table import TablePrior, robot_table_prior

SMALL = {"x_range": (0.45, 1.05), "y_range": (-0.45, 0.45)}  # a 0.6 x 0.9 m table


@pytest.fixture(scope="module")
def prior():
    return robot_table_prior()


def test_the_band_comes_from_the_arm(prior):
    lo, hi = prior.band
    # Justina's arm base is 1.2 m up: the floor is far below, a 0.75 m table inside
    assert 0.2 < lo < 0.6 and 1.0 < hi < 1.5
    assert 0.5 < prior.reach < 0.9
    # a lower grasp height widens the band upward
    assert robot_table_prior(min_grasp_height=0.0).band[1] > hi


@pytest.mark.parametrize("height, tilt, pan", [(0.6, 0.5, 0.0), (0.75, 0.45, 0.2), (0.7, 0.4, 0.0),
                                               (0.65, 0.5, -0.3), (0.9, 0.55, -0.2)])
def test_floor_in_view_gives_the_table(height, tilt, pan):
    scene = make_scene([place("juice box", 0.8, 0.1 * np.sign(pan), 0.3)], Table(height, **SMALL),
                       camera_pose=head_camera_pose(pan, tilt), rng=7)
    without = perceive(scene.cloud, table_prior=None)
    assert abs(without.plane.offset) < 0.02  # the floor, the largest plane, without the prior
    found = perceive(scene.cloud)
    assert -found.plane.offset == pytest.approx(height, abs=0.01)
    assert len(found.objects) == 1
    assert found.objects[0].height == pytest.approx(0.135, abs=0.01)


def test_floor_and_wall_only_is_no_table():
    scene = make_scene([], Table(0.75, x_range=(5.0, 5.1), y_range=(5.0, 5.1)),
                       camera_pose=head_camera_pose(0.0, 0.45), wall_x=1.6, rng=3)
    with pytest.raises(NoTableFound,
                       match=r"largest horizontal plane at z = [-]?0\.00 m is below the "
                             r"reachable band 0\.\d\d-1\.\d\d m"):
        perceive(scene.cloud)


def test_the_top_of_a_large_box_is_not_the_table():
    box = SceneObject("crate", "box", (0.6, 0.7, 0.15), 0.75, 0.0)  # a top larger than a bare table
    scene = make_scene([box], Table(0.7), rng=4)
    found = perceive(scene.cloud)
    assert -found.plane.offset == pytest.approx(0.7, abs=0.01)
    seen = found.plane.settings["planes_seen"]
    assert any("stands on the plane" in c.reason for c in seen)


def test_tall_boxes_near_the_robot_do_not_make_their_tops_the_table():
    # two cereal boxes and a paper bag (0.22-0.24 m tall) at the bottom of the image: their
    # tops, at about 0.99 m, are inside the reachable band, cut by the image border, and their
    # union spans more than a table's least side; the table is partly hidden behind them
    objects = [place("cereal box", 0.314, -0.454, 1.18), place("cereal box", 0.315, -0.165, 0.65),
               place("paper bag", 0.452, -0.518, 0.5), place("juice box", 0.368, -0.322, 1.18),
               place("book", 0.354, 0.007, -0.41)]
    scene = make_scene(objects, Table(0.75), camera_pose=head_camera_pose(-0.3, 0.85), rng=0)
    found = perceive(scene.cloud)
    assert -found.plane.offset == pytest.approx(0.75, abs=0.005)
    assert found.plane.normal[2] > np.cos(np.radians(0.5))
    assert len(found.objects) == 5
    tops = [c for c in found.plane.settings["planes_seen"] if c.height > 0.9]
    assert tops and all("too small for a table" in c.reason for c in tops)
    assert all(c.width < 0.1 for c in tops)  # one box top, not the three together


@pytest.mark.parametrize("x, y, height, pan", [(0.35, 0.0, 0.2, 0.0), (0.3, -0.2, 0.25, -0.3)])
def test_a_bare_box_top_cut_by_the_image_border_is_not_the_table(x, y, height, pan):
    # a box nearer the arm than the table's visible part, its top large enough for a table's
    # least area and side but bare, and cut by the image border like the table beneath it
    crate = SceneObject("crate", "box", (0.3, 0.3, height), x, y, 0.0)
    objects = [crate, place("juice box", 0.7, 0.1), place("cereal box", 0.8, -0.2, 0.3)]
    scene = make_scene(objects, Table(0.75), camera_pose=head_camera_pose(pan, 0.85), rng=0)
    found = perceive(scene.cloud)
    assert -found.plane.offset == pytest.approx(0.75, abs=0.005)
    assert len(found.objects) == 3
    top = [c for c in found.plane.settings["planes_seen"] if c.height > 0.9]
    assert len(top) == 1 and top[0].truncated and top[0].objects == 0
    assert "has the evidence of a table" in top[0].reason


def test_a_chair_seat_is_too_small(prior):
    # a 0.4 x 0.4 m seat at 0.45 m in front of the robot, all of it in view, and the floor
    seat = Table(0.45, x_range=(0.55, 0.95), y_range=(-0.2, 0.2))
    scene = make_scene([], seat, camera_pose=head_camera_pose(0.0, 0.8), rng=5)
    with pytest.raises(NoTableFound, match="too small for a table"):
        perceive(scene.cloud)


def test_a_bare_table_cut_by_the_image_border_is_the_table():
    # the head looks far: a strip of a bare table at the bottom of the image, the floor beyond
    scene = make_scene([], Table(0.66, **SMALL), camera_pose=head_camera_pose(0.1, 0.45), rng=11)
    seen = perceive(scene.cloud)
    assert -seen.plane.offset == pytest.approx(0.66, abs=0.01)
    chosen = [c for c in seen.plane.settings["planes_seen"] if not c.reason]
    assert chosen and chosen[0].truncated and chosen[0].objects == 0


def test_explicit_height_range_and_choice_override():
    scene = make_scene([], Table(0.75, **SMALL), camera_pose=head_camera_pose(0.0, 0.5), rng=6)
    floor = perceive(scene.cloud, plane_options={"height_range": (-0.1, 0.1)})
    assert abs(floor.plane.offset) < 0.02
    highest = perceive(scene.cloud, table_choice="highest")
    assert -highest.plane.offset == pytest.approx(0.75, abs=0.01)


def test_bad_prior_arguments():
    with pytest.raises(InvalidInput, match="table choice must be one of"):
        TablePrior((0.4, 1.2), (0.0, 0.0), 0.7, choice="lowest")
    with pytest.raises(InvalidInput, match="low < high"):
        TablePrior((1.2, 0.4), (0.0, 0.0), 0.7)
    with pytest.raises(InvalidInput, match="table_prior must be 'robot'"):
        perceive(make_scene([], rng=1).cloud, table_prior="justina")
    with pytest.raises(InvalidInput, match="min_grasp_height"):
        robot_table_prior(min_grasp_height=0.2, max_grasp_height=0.1)
