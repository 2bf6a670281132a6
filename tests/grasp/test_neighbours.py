"""Grasps next to other objects: the hand and the arm keep their margin to every neighbour."""

from __future__ import annotations

from types import SimpleNamespace

import coal
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.collision.obstacles import Obstacles, box_obstacle
from optgrasp.errors import InvalidInput
from optgrasp.grasp.gripper import JUSTINA_GRIPPER
from optgrasp.grasp.neighbours import NeighbourCheck, hand_boxes, tool_reach
from optgrasp.grasp.planner import plan_grasp
from optgrasp.grasp.settings import PlannerSettings
from optgrasp.perception.synthetic import CATALOGUE

JUICE = CATALOGUE["juice box"].size
AT = (0.38, -0.22, 0.0)


def _box_distance(T1, e1, T2, e2):
    """coal's distance between two boxes (independent of the planner's geometry)."""
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    return coal.distance(coal.Box(*e1), coal.Transform3s(T1[:3, :3], T1[:3, 3]),
                         coal.Box(*e2), coal.Transform3s(T2[:3, :3], T2[:3, 3]), req, res)


def _hand_clearance(robot, plan, box, n=40):
    """Smallest coal distance of the open hand to ``box`` on the joint-space line from the
    pre-grasp to the grasp, sampled densely."""
    frames, extents = hand_boxes(JUSTINA_GRIPPER)
    worst = np.inf
    for s in np.linspace(0.0, 1.0, n):
        T = robot.fk(plan.q_pregrasp + s * (plan.q - plan.q_pregrasp))
        for F, e in zip(frames, extents, strict=True):
            worst = min(worst, _box_distance(T @ F, e, *box))
    return worst


@pytest.fixture(scope="module")
def side_plan(robot, make_object):
    plan = plan_grasp(robot, make_object(JUICE, *AT))
    assert plan.success and plan.family == "side"
    return plan


@pytest.fixture(scope="module")
def at_the_finger(side_plan):
    """A 3 x 2 x 4 cm box just outside the default grasp's open finger, turned with the hand."""
    frames, _ = hand_boxes(JUSTINA_GRIPPER)
    G = side_plan.grasp_pose
    F = G @ frames[1]
    out = np.sign((F[:3, 3] - G[:3, 3]) @ G[:3, 1]) * G[:3, 1]
    B = np.eye(4)
    B[:3, :3] = G[:3, :3]
    B[:3, 3] = F[:3, 3] + 0.012 * out
    return B, np.array([0.03, 0.02, 0.04])


def test_a_grasp_whose_finger_passes_through_a_neighbour_is_rejected(robot, make_object,
                                                                       side_plan, at_the_finger):
    obstacles = Obstacles([box_obstacle(at_the_finger, name="object 1")])
    assert _hand_clearance(robot, side_plan, at_the_finger) < 0.0  # the finger goes through
    why = NeighbourCheck(robot, JUSTINA_GRIPPER, obstacles, 0.01, 0.005).why(
        side_plan.q, side_plan.q_pregrasp, side_plan.q_lift)
    assert why.startswith("blocked by object 1: the open finger is ")
    assert "(margin 10.0 mm + " in why
    plan = plan_grasp(robot, make_object(JUICE, *AT), obstacles=obstacles)
    assert plan.success
    assert plan.label != side_plan.label or not np.allclose(plan.grasp_pose,
                                                            side_plan.grasp_pose, atol=0.01)
    assert _hand_clearance(robot, plan, at_the_finger) >= 0.01
    assert plan.settings["obstacles"] == ["object 1"]
    # a family with no grasp left says which neighbour is in the way
    for reason in plan.reasons.values():
        if "blocked by" in reason:
            assert "blocked by object 1" in reason


def test_a_boxed_in_object_has_no_grasp_and_the_reasons_name_the_walls(robot, make_object):
    c = np.array([AT[0], AT[1], 0.75 + JUICE[2] / 2])
    walls = []
    for k, (offset, size) in enumerate([
            ([0.075, 0, 0], [0.02, 0.3, 0.3]), ([-0.075, 0, 0], [0.02, 0.3, 0.3]),
            ([0, 0.06, 0], [0.3, 0.02, 0.3]), ([0, -0.06, 0], [0.3, 0.02, 0.3]),
            ([0, 0, 0.095], [0.3, 0.3, 0.02])]):
        F = np.eye(4)
        F[:3, 3] = c + offset
        walls.append(box_obstacle((F, size), voxel=0.02, name=f"wall {k}"))
    plan = plan_grasp(robot, make_object(JUICE, *AT), obstacles=Obstacles(walls))
    assert not plan.success
    assert any("blocked by wall" in r for r in plan.reasons.values())


def _scene(objects):
    plane = SimpleNamespace(normal=np.array([0.0, 0.0, 1.0]), offset=-0.75)
    return SimpleNamespace(plane=plane, objects=tuple(objects), frame="base")


def test_the_scene_s_other_objects_are_the_default_obstacles(robot, make_object, side_plan,
                                                             at_the_finger):
    target = make_object(JUICE, *AT)
    B, ext = at_the_finger
    corners = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)]) * ext / 2
    pts = corners @ B[:3, :3].T + B[:3, 3]
    neighbour = SimpleNamespace(frame=B, extents=ext, points=np.repeat(pts, 4, axis=0))
    far = make_object(JUICE, 0.40, 0.30, 0.0)
    plan = plan_grasp(robot, target, _scene([far, target, neighbour]))
    names = plan.settings["obstacles"]
    assert names == ["object 0 (0.10 x 0.06 x 0.14 m)", "object 2 (0.03 x 0.02 x 0.04 m)"]
    assert plan.success and _hand_clearance(robot, plan, at_the_finger) >= 0.01
    # an explicit empty set turns the check off: the default grasp again
    again = plan_grasp(robot, target, _scene([far, target, neighbour]), obstacles=Obstacles())
    assert again.label == side_plan.label and again.settings["obstacles"] == []


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_tool_reach_bounds_the_motion_of_the_hand(robot, seed):
    rng = np.random.default_rng(seed)
    q = robot.random_q(1, rng)[0]
    dq = rng.uniform(-0.05, 0.05, robot.nq)
    pts = JUSTINA_GRIPPER.hand_points()
    extent = float(np.max(np.linalg.norm(pts, axis=1)))
    bound = float(np.abs(dq) @ tool_reach(robot, extent))
    A, B = robot.fk(q), robot.fk(q + dq)
    moved = np.linalg.norm((pts @ B[:3, :3].T + B[:3, 3]) - (pts @ A[:3, :3].T + A[:3, 3]),
                           axis=1)
    assert moved.max() <= bound + 1e-12


@pytest.mark.parametrize("kwargs, match", [
    ({"obstacle_margin": -0.01}, "PlannerSettings.obstacle_margin must be a finite length"),
    ({"obstacle_margin": float("nan")}, "PlannerSettings.obstacle_margin must be a finite"),
    ({"obstacle_step": 0.0}, "PlannerSettings.obstacle_step must be a finite number > 0"),
])
def test_bad_obstacle_settings(kwargs, match):
    with pytest.raises(InvalidInput, match=match):
        PlannerSettings(**kwargs)


def test_bad_obstacles(robot, make_object):
    with pytest.raises(InvalidInput, match="obstacles must be an Obstacles"):
        plan_grasp(robot, make_object(JUICE, *AT), obstacles="the other objects")
