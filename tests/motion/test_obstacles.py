"""Trajectories and routes past the other objects on the table."""

from __future__ import annotations

import numpy as np
import pytest

from optgrasp.collision import geometry as col
from optgrasp.collision.geometry import arm_geometry
from optgrasp.collision.obstacles import Obstacles, box_obstacle
from optgrasp.errors import InvalidInput
from optgrasp.motion.route import RouteSettings, find_route
from optgrasp.motion.settings import MotionSettings
from optgrasp.motion.trajectory import Waypoint, plan_motion

from ..collision.test_checker import Q_HIGH
from .conftest import OBJECT_CENTRE, OBJECT_EXTENTS, POSES, dense_path


def _box(centre, extents):
    F = np.eye(4)
    F[:3, 3] = centre
    return F, np.asarray(extents, float)


#: a 7 cm tall box under the way of the carried juice box from the lift to the retreat
LOW = _box([0.35, -0.25, 0.785], [0.02, 0.04, 0.07])
#: the juice box as held at the lift configuration
LIFTED = _box(OBJECT_CENTRE + [0, 0, 0.08], OBJECT_EXTENTS)


def _neighbour(box, name="neighbour"):
    return Obstacles([box_obstacle(box, name=name)])


def _true_clearance(robot, path, box, step=0.002):
    """Densely sampled clearance (m) of every arm shape along ``path`` to the true box
    (coal), independent of the voxel balls."""
    geom = arm_geometry(robot)
    obstacle = col.as_box(box)
    return min(col.clearance(obstacle, geom.shapes, geom.poses(Q))[0]
               for Q in dense_path(geom, path, step))


def test_a_far_neighbour_is_recorded_and_passes(robot, pick_plan, scene_q, table_plane,
                                                juice_box):
    far = _neighbour(_box([0.40, 0.10, 0.80], [0.06, 0.06, 0.10]), "object 1")
    traj = plan_motion(robot, scene_q["home"], pick_plan, table=table_plane, target=juice_box,
                       obstacles=far)
    assert traj.success, traj.message
    for seg in traj.segments:
        assert seg.clearance.obstacle_name == "object 1"
        assert seg.clearance.obstacle > MotionSettings().obstacle_margin
    assert traj.segments[0].clearance.obstacle_shape != ""


def test_approaching_through_a_neighbour_is_reported(robot, pick_plan, scene_q):
    mid = robot.fk(0.5 * (scene_q["home"] + scene_q["pregrasp"]))[:3, 3]
    block = _neighbour(_box(mid + [-0.04, 0.0, 0.0], [0.03, 0.12, 0.03]), "object 2")
    traj = plan_motion(robot, scene_q["home"], pick_plan, obstacles=block)
    assert traj.status == "obstacle_collision"
    assert traj.segments[0].status == "obstacle_collision"
    assert traj.message.startswith("segment 'approach': ")
    assert "mm from object 2 at t = " in traj.message and "(margin 5.0 mm)" in traj.message
    # a zero margin lets the fingers brush past it
    assert plan_motion(robot, scene_q["home"], pick_plan, obstacles=Obstacles()).success


def test_a_carried_object_that_sweeps_a_neighbour_is_blocked(robot, scene_q):
    carry = Waypoint(scene_q["retreat"], "retreat", carry=True, object_shapes="none")
    wide = MotionSettings(obstacle_margin=0.01)  # the carried object passes 5-10 mm above it
    traj = plan_motion(robot, scene_q["lift"], [carry], target=LIFTED,
                       obstacles=_neighbour(LOW), settings=wide)
    assert traj.status == "obstacle_collision"
    assert traj.message.startswith("segment 'retreat': carried_object is ")
    assert "mm from neighbour at t = " in traj.message
    assert traj.segments[0].clearance.obstacle_shape == "carried_object"
    # the arm alone passes over it
    bare = Waypoint(scene_q["retreat"], "retreat", object_shapes="none")
    assert plan_motion(robot, scene_q["lift"], [bare], target=LIFTED,
                       obstacles=_neighbour(LOW), settings=wide).success


def test_a_carried_object_goes_over_the_neighbour(robot, scene_q):
    way = [Waypoint(np.array(Q_HIGH["lift"]), "up", carry=True, object_shapes="none"),
           Waypoint(np.array(Q_HIGH["retreat"]), "back", carry=True, object_shapes="none"),
           Waypoint(scene_q["retreat"], "down", carry=True, object_shapes="none")]
    exact = MotionSettings(carry_pad=0.0)  # the object exactly where the grasp holds it
    traj = plan_motion(robot, scene_q["lift"], way, target=LIFTED, obstacles=_neighbour(LOW),
                       settings=exact)
    assert traj.success, traj.message
    assert all(s.clearance.obstacle_shape for s in traj.segments)


def test_the_carried_object_is_grown_by_its_pad_away_from_its_spot(robot, scene_q):
    """1 cm above the neighbour at the lift: a 2 cm pad (the object may have slipped in the
    hand) reaches into it. Coming down there on a carry segment is refused, on a near one
    (the object as held) it is not; leaving from there is allowed, as long as the object
    does not come nearer than it starts."""
    high = np.array(Q_HIGH["lift"])
    down = [Waypoint(scene_q["lift"], "down", carry=True, object_shapes="none")]
    held_high = robot.fk(high) @ np.linalg.inv(robot.fk(scene_q["lift"])) @ LIFTED[0]
    traj = plan_motion(robot, high, down, target=(held_high, LIFTED[1]),
                       obstacles=_neighbour(LOW))
    assert traj.status == "obstacle_collision"
    assert traj.message.startswith("segment 'down': carried_object is ")
    near = [Waypoint(scene_q["lift"], "down", near=True, carry=True, object_shapes="none")]
    assert plan_motion(robot, high, near, target=(held_high, LIFTED[1]),
                       obstacles=_neighbour(LOW)).success
    assert plan_motion(robot, high, down, target=(held_high, LIFTED[1]),
                       obstacles=_neighbour(LOW),
                       settings=MotionSettings(carry_pad=0.005)).success
    up = [Waypoint(high, "up", carry=True, object_shapes="none")]
    assert plan_motion(robot, scene_q["lift"], up, target=LIFTED,
                       obstacles=_neighbour(LOW)).success


def test_route_around_a_neighbour(robot, scene_q, table_plane):
    home, pre = scene_q["home"], scene_q["pregrasp"]
    mid = robot.fk(0.5 * (home + pre))[:3, 3]
    box = _box(mid + [-0.04, 0.0, 0.0], [0.03, 0.12, 0.03])  # across the fingers
    assert _true_clearance(robot, [home, pre], box) < 0.0
    r = find_route(robot, home, pre, table=table_plane, obstacles=_neighbour(box),
                   settings=RouteSettings(seed=2))
    assert r.success, r.message
    assert len(r.vias) >= 1
    path = [home, *r.vias, pre]
    assert _true_clearance(robot, path, box) >= MotionSettings().obstacle_margin
    traj = plan_motion(robot, home, list(r.vias) + [pre], table=table_plane,
                       obstacles=_neighbour(box))
    assert traj.success, traj.message


def test_route_from_a_configuration_touching_a_neighbour(robot, scene_q):
    hand = POSES["home"][:3, 3]
    touching = _neighbour(_box(hand + [-0.02, 0.06, 0.0], [0.02, 0.02, 0.02]), "object 4")
    r = find_route(robot, scene_q["home"], scene_q["pregrasp"], obstacles=touching)
    assert not r.success
    assert r.message.startswith("the start configuration is in collision: ")
    assert "from object 4 (margin 5.0 mm)" in r.message


def test_bad_obstacles(robot, pick_plan, scene_q):
    with pytest.raises(InvalidInput, match="obstacles must be an Obstacles"):
        plan_motion(robot, scene_q["home"], pick_plan, obstacles="boxes")
    with pytest.raises(InvalidInput, match="obstacles must be an Obstacles"):
        find_route(robot, scene_q["home"], scene_q["pregrasp"], obstacles=42)
    with pytest.raises(InvalidInput, match="obstacle_margin must be a finite number >= 0"):
        MotionSettings(obstacle_margin=-0.01)
