from types import SimpleNamespace

import numpy as np

from optgrasp.motion.pick_motion import PickMotion, plan_pick_motion
from optgrasp.outcome import Infeasible

from .conftest import FakeObject


def _plan(robot, scene_q):
    """A one-grasp plan (a side grasp, no alternatives) of the shared scene."""
    return SimpleNamespace(label="side", alternatives=(), q=scene_q["grasp"],
                           q_pregrasp=scene_q["pregrasp"], q_lift=scene_q["lift"],
                           pregrasp_pose=robot.fk(scene_q["pregrasp"]),
                           lift_pose=robot.fk(scene_q["lift"]), q_retreat=None, success=True)


def _wall():
    """A box around the whole workspace in front of the robot: nothing is clear of it."""
    F = np.eye(4)
    F[:3, 3] = (0.4, -0.25, 0.9)
    return FakeObject(F, np.array([0.6, 0.8, 0.8]))


def test_a_target_inside_the_arm_s_path_leaves_every_attempt_with_a_reason(robot, scene_q):
    found = plan_pick_motion(robot, scene_q["home"], _plan(robot, scene_q), table=None,
                             target=_wall())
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

    calls = []

    def found_but_blocked(robot, q_from, q_to, **kwargs):
        # a route the search accepts but the trajectory check does not
        calls.append(q_to)
        return SimpleNamespace(success=True, message="", vias=np.array([0.5 * (q_from + q_to)]))

    monkeypatch.setattr(pm, "find_route", found_but_blocked)

    found = plan_pick_motion(robot, scene_q["home"], _plan(robot, scene_q), table=None,
                             target=_wall())
    assert not found.success
    assert len(calls) == 1
    assert any("via route1" in a for a in found.attempts)
