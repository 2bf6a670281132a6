from types import SimpleNamespace

import numpy as np

from optgrasp.motion.pick_motion import PickMotion, plan_pick_motion
from optgrasp.outcome import Infeasible

from .conftest import FakeObject


def test_a_target_inside_the_arm_s_path_leaves_every_attempt_with_a_reason(robot, scene_q):
    # a box around the whole workspace in front of the robot: nothing can be clear of it
    F = np.eye(4)
    F[:3, 3] = (0.4, -0.25, 0.9)
    wall = FakeObject(F, np.array([0.6, 0.8, 0.8]))

    class Plan:
        label, alternatives = "side", ()
        q, q_pregrasp, q_lift = scene_q["grasp"], scene_q["pregrasp"], scene_q["lift"]
        pregrasp_pose = robot.fk(scene_q["pregrasp"])
        lift_pose = robot.fk(scene_q["lift"])
        q_retreat, success = None, True

    found = plan_pick_motion(robot, scene_q["home"], Plan(), table=None, target=wall)
    assert isinstance(found, PickMotion) and not found.success and found.grasp_index is None
    assert found.attempts and all(a.startswith("side via ") for a in found.attempts)
    assert found.reason.startswith("no collision-free motion for any grasp (side via none: ")
    assert found.trajectory is not None and not found.trajectory.success


def test_infeasible_is_false_and_says_why():
    why = Infeasible("the pre-grasp is inside the table")
    assert not why and why.reason == "the pre-grasp is inside the table"


def test_a_searched_route_whose_trajectory_still_collides_is_searched_once(robot, scene_q,
                                                                          monkeypatch):
    import optgrasp.motion.pick_motion as pm

    F = np.eye(4)
    F[:3, 3] = (0.4, -0.25, 0.9)
    wall = FakeObject(F, np.array([0.6, 0.8, 0.8]))
    calls = []

    def found_but_blocked(robot, q_from, q_to, **kwargs):
        # a route the search accepts but the trajectory check does not
        calls.append(q_to)
        return SimpleNamespace(success=True, message="", vias=np.array([0.5 * (q_from + q_to)]))

    monkeypatch.setattr(pm, "find_route", found_but_blocked)

    class Plan:
        label, alternatives = "side", ()
        q, q_pregrasp, q_lift = scene_q["grasp"], scene_q["pregrasp"], scene_q["lift"]
        pregrasp_pose = robot.fk(scene_q["pregrasp"])
        lift_pose = robot.fk(scene_q["lift"])
        q_retreat, success = None, True

    found = plan_pick_motion(robot, scene_q["home"], Plan(), table=None, target=wall)
    assert not found.success
    assert len(calls) == 1
    assert any("via route1" in a for a in found.attempts)
