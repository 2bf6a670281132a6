import math

import numpy as np

from optgrasp.grasp import candidates as cand
from optgrasp.grasp.gripper import JUSTINA_GRIPPER
from optgrasp.grasp.planner import PlannerSettings
from optgrasp.grasp.target import box_target
from optgrasp.grasp.warmstart import WarmStarter, offset_poses
from optgrasp.ik.cost import CostWeights


def test_a_start_switches_branch_when_the_cheapest_grasp_ik_cannot_back_off(robot):
    # a chocolate bar near the arm: the cheapest IK of the top grasp has the elbow at its
    # lower limit, from where neither the pre-grasp nor the lift is reachable nearby
    c, s = math.cos(1.09), math.sin(1.09)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = (0.381, -0.332, 0.7605)
    target = box_target(T, (0.16, 0.06, 0.021), "box", 0.75)
    settings = PlannerSettings()
    v = [v for v in cand.variants(target, JUSTINA_GRIPPER, families=("top",),
                                  object_margin=0.01)[0] if v.label == "top@pi"][0]
    warm = WarmStarter(robot, settings, CostWeights())
    cheapest = warm.grasp(target, v, v.nominal)
    G = cand.grasp_pose(target, v.family, v.nominal, v.flipped)
    P, L = offset_poses(target, G, v.backoff(settings.pregrasp_distance,
                                             settings.pregrasp_clearance), settings.lift_height)
    assert cheapest.success and warm._near((P, L), cheapest.q) == [None, None]
    start = warm.complete(target, v, v.nominal, cheapest)
    assert start.complete
    np.testing.assert_allclose(robot.fk(start.q), G, atol=1e-6)
    for q in (start.q_pre, start.q_lift):
        assert np.max(np.abs(q - start.q)) <= settings.max_posture_change
    np.testing.assert_allclose(robot.fk(start.q_pre)[:3, 3], P[:3, 3], atol=1e-4)
