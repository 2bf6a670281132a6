import math

import numpy as np
import pytest

from optgrasp.errors import InvalidInput
from optgrasp.grasp import candidates as cand
from optgrasp.grasp.baselines import (
    FIXED_HAND,
    HALF_TURN,
    plan_position_only,
    plan_thesis,
    thesis_hand,
)
from optgrasp.grasp.candidates import FAMILIES
from optgrasp.grasp.checks import check_grasp
from optgrasp.grasp.gripper import JUSTINA_GRIPPER, Gripper
from optgrasp.grasp.planner import plan_grasp
from optgrasp.grasp.settings import GraspWeights, PlannerSettings
from optgrasp.grasp.target import grasp_target
from optgrasp.ik.cost import thesis_cost
from optgrasp.perception.synthetic import CATALOGUE

JUICE = CATALOGUE["juice box"].size


def _backoff(plan, obj) -> float:
    """The pre-grasp distance of the plan's variant: 0.08 m, or more for a deep grasp."""
    vs, _ = cand.variants(grasp_target(obj), JUSTINA_GRIPPER, object_margin=0.01)
    d = PlannerSettings().backoff(next(v for v in vs if v.label == plan.label))
    assert 0.08 <= d < 0.1
    return d


@pytest.fixture(scope="module")
def juice_plan(robot, make_object):
    return plan_grasp(robot, make_object(JUICE, 0.36, -0.22, 0.6))


def test_plan_poses_configurations_and_cost(robot, juice_plan, make_object):
    plan = juice_plan
    assert plan.success and plan.family in FAMILIES and plan.strategy == "optimised"
    np.testing.assert_allclose(robot.fk(plan.q), plan.grasp_pose, atol=1e-12)
    np.testing.assert_allclose(robot.fk(plan.q_pregrasp), plan.pregrasp_pose, atol=1e-12)
    np.testing.assert_allclose(robot.fk(plan.q_lift), plan.lift_pose, atol=1e-12)
    back = plan.grasp_pose[:3, 3] - plan.pregrasp_pose[:3, 3]
    np.testing.assert_allclose(back, _backoff(plan, make_object(JUICE, 0.36, -0.22, 0.6))
                               * plan.grasp_pose[:3, 2], atol=2e-4)
    np.testing.assert_allclose(plan.lift_pose[:3, 3] - plan.grasp_pose[:3, 3], [0, 0, 0.10],
                               atol=2e-4)
    for q in (plan.q, plan.q_pregrasp, plan.q_lift):
        assert robot.within_limits(q)
    assert plan.cost == pytest.approx(sum(plan.cost_terms.values()))
    assert plan.cost_terms["joint"] == pytest.approx(thesis_cost(plan.q))
    assert plan.thesis_cost == plan.cost_terms["joint"]
    costs = [plan.cost] + [a.cost for a in plan.alternatives]
    assert costs == sorted(costs)
    T = make_object(JUICE, 0.36, -0.22, 0.6).frame
    assert check_grasp(robot, plan, T, JUICE, JUSTINA_GRIPPER).ok
    assert set(plan.timings) == {"variants", "warm_start", "search"}
    assert plan.settings["gripper"]["max_opening"] == JUSTINA_GRIPPER.max_opening


def test_planning_is_deterministic(robot, juice_plan, make_object):
    again = plan_grasp(robot, make_object(JUICE, 0.36, -0.22, 0.6))
    np.testing.assert_array_equal(again.q, juice_plan.q)
    assert again.label == juice_plan.label


@pytest.mark.parametrize("x, y, yaw", [(0.36, -0.20, 1.2), (0.42, -0.30, 0.3)])
def test_flat_bar_is_taken_from_above_with_the_fingertips_off_the_table(robot, make_object,
                                                                         x, y, yaw):
    size = CATALOGUE["chocolate bar"].size
    obj = make_object(size, x, y, yaw)
    plan = plan_grasp(robot, obj)
    assert plan.success and plan.family == "top"
    assert "too low for a side grasp" in plan.reasons["side"]
    assert check_grasp(robot, plan, obj.frame, size, JUSTINA_GRIPPER).ok
    tips = JUSTINA_GRIPPER.hand_points() @ plan.grasp_pose[:3, :3].T + plan.grasp_pose[:3, 3]
    assert tips[:, 2].min() >= 0.75 + JUSTINA_GRIPPER.table_clearance - 1e-3


def test_nothing_can_hold_a_large_lying_book(robot, make_object):
    plan = plan_grasp(robot, make_object((0.23, 0.16, 0.03), 0.4, -0.2, 0.5))
    assert not plan.success and plan.grasp_pose is None and plan.q is None
    assert math.isinf(plan.cost) and plan.alternatives == ()
    assert set(plan.reasons) == set(FAMILIES)
    assert all(r.startswith("too wide") for r in plan.reasons.values())


def test_out_of_reach_object_gives_reasons(robot, make_object):
    plan = plan_grasp(robot, make_object(JUICE, 1.2, 0.6, 0.0))
    assert not plan.success
    assert all("unreachable" in r for r in plan.reasons.values())


def test_wider_gripper_holds_a_wide_bag(robot, make_object):
    size = (0.18, 0.10, 0.22)
    bag = make_object(size, 0.38, -0.22, 0.2)
    assert not plan_grasp(robot, bag).success
    wide = Gripper(max_opening=0.14, base_opening=0.12, palm_height=0.18)
    plan = plan_grasp(robot, bag, gripper=wide)
    assert plan.success
    assert check_grasp(robot, plan, bag.frame, size, wide).ok


def test_travel_weight_pulls_towards_the_current_configuration(robot, make_object):
    obj = make_object(CATALOGUE["milk drink"].size, 0.36, -0.18, 0.0, shape="cylinder")
    q_now = np.array([0.6, 0.3, -0.5, 1.2, 0.4, -0.6, 0.2])
    free = plan_grasp(robot, obj, q_current=q_now, weights=GraspWeights(travel=0.0))
    pulled = plan_grasp(robot, obj, q_current=q_now, weights=GraspWeights(travel=5.0))
    assert free.success and pulled.success
    assert np.sum((pulled.q - q_now) ** 2) < np.sum((free.q - q_now) ** 2)
    assert pulled.cost_terms["travel"] > 0 and free.cost_terms["travel"] == 0


def test_refine_all_lists_more_alternatives(robot, make_object):
    obj = make_object(JUICE, 0.36, -0.22, 0.6)
    one = plan_grasp(robot, obj)
    every = plan_grasp(robot, obj, settings=PlannerSettings(refine_all=True))
    assert len(every.alternatives) >= len(one.alternatives)
    assert every.cost <= one.cost + 1e-9


def test_families_can_be_restricted(robot, make_object):
    plan = plan_grasp(robot, make_object(JUICE, 0.36, -0.22, 0.6),
                      settings=PlannerSettings(families=("side",)))
    assert plan.success and plan.family == "side"
    assert all(a.family == "side" for a in plan.alternatives)


def test_baselines(robot, make_object):
    milk = make_object(CATALOGUE["milk drink"].size, 0.32, -0.12, 0.0, shape="cylinder")
    old = plan_position_only(robot, milk)
    assert old.success and old.strategy == "position_only"
    np.testing.assert_allclose(old.grasp_pose[:3, :3], FIXED_HAND, atol=1e-6)
    np.testing.assert_allclose(old.grasp_pose[:3, 3], milk.centroid, atol=1e-4)
    thesis = plan_thesis(robot, milk)
    assert thesis.success and thesis.strategy == "thesis" and thesis.family == "side"
    assert thesis.cost == pytest.approx(thesis_cost(thesis.q))
    # the optimiser searches a superset of the thesis' grasps
    assert plan_grasp(robot, milk).thesis_cost <= thesis.cost + 1e-6


def test_thesis_hand_tall_and_lying():
    c, s = math.cos(0.3), math.sin(0.3)
    tall = np.array([[0, 0, 0.1], [0.05 * c, 0.05 * s, 0], [-0.02 * s, 0.02 * c, 0]])
    R, family = thesis_hand(tall)
    assert family == "side"
    assert abs(R[2, 2]) < 1e-12 and R[0, 2] > 0                # horizontal, away from the robot
    assert abs(R[:3, 1] @ np.array([-s, c, 0])) == pytest.approx(1.0)   # closes on the minor axis
    lying = np.array([[0.1 * c, 0.1 * s, 0], [-0.05 * s, 0.05 * c, 0], [0, 0, 0.01]])
    R, family = thesis_hand(lying)
    assert family == "top" and R[2, 2] == pytest.approx(-1.0)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    # from above the fingers close across the narrow side, not along the major axis
    assert abs(R[:3, 1] @ np.array([-s, c, 0])) == pytest.approx(1.0)


def test_thesis_plan_takes_the_half_turn_of_the_hand_when_only_it_is_reachable(robot,
                                                                                make_object):
    book = make_object(CATALOGUE["book"].size, 0.36, -0.22, 0.0)    # flat, narrow side along y
    R, family = thesis_hand(book.axes)
    assert family == "top" and abs(R[1, 1]) == pytest.approx(1.0)
    plan = plan_thesis(robot, book)
    assert plan.success and plan.family == "top"
    np.testing.assert_allclose(plan.grasp_pose[:3, :3], R @ HALF_TURN, atol=1e-4)
    np.testing.assert_allclose(plan.grasp_pose[:3, 3], book.centroid, atol=1e-4)
    assert check_grasp(robot, plan, book.frame, CATALOGUE["book"].size, JUSTINA_GRIPPER).ok
    unturned = plan_thesis(robot, make_object(CATALOGUE["book"].size, 0.36, -0.22, 1.047))
    assert unturned.success                                          # the hand as computed
    R2, _ = thesis_hand(make_object(CATALOGUE["book"].size, 0.36, -0.22, 1.047).axes)
    np.testing.assert_allclose(unturned.grasp_pose[:3, :3], R2, atol=1e-4)


@pytest.mark.parametrize("yaw", [0.0, 1.047])
def test_thesis_plan_with_the_golden_search_takes_the_same_hand(robot, make_object, yaw):
    book = make_object(CATALOGUE["book"].size, 0.36, -0.22, yaw)
    grid, golden = plan_thesis(robot, book), plan_thesis(robot, book, ik_search="golden")
    assert grid.success and golden.success
    np.testing.assert_allclose(golden.grasp_pose, grid.grasp_pose, atol=1e-4)
    assert golden.thesis_cost <= grid.thesis_cost + 1e-3
    with pytest.raises(InvalidInput, match=r"ik_search must be 'grid' or 'golden', got 'fast'"):
        plan_thesis(robot, book, ik_search="fast")


def test_bad_input_is_named(robot, make_object):
    obj = make_object(JUICE)
    with pytest.raises(InvalidInput, match=r"unknown grasp family 'pinch'"):
        plan_grasp(robot, obj, settings=PlannerSettings(families=("pinch",)))
    with pytest.raises(InvalidInput, match=r"GraspWeights.travel must be a finite number >= 0"):
        GraspWeights(travel=-1.0)
    with pytest.raises(InvalidInput, match=r"q_current must have shape \(7,\)"):
        plan_grasp(robot, obj, q_current=[0.0, 0.0])
    with pytest.raises(InvalidInput, match=r"q_current is outside the joint limits"):
        plan_grasp(robot, obj, q_current=[3.0] * 7)
    with pytest.raises(InvalidInput, match=r"robot must be a Robot"):
        plan_grasp("justina", obj)
    with pytest.raises(InvalidInput, match=r"gripper must be a Gripper"):
        plan_grasp(robot, obj, gripper={"max_opening": 0.1})
    with pytest.raises(InvalidInput, match=r"weights must be a GraspWeights"):
        plan_grasp(robot, obj, weights={"travel": 1})
    with pytest.raises(InvalidInput, match=r"PlannerSettings.max_iter must be an integer >= 1"):
        PlannerSettings(max_iter=0)
    with pytest.raises(InvalidInput, match=r"PlannerSettings.lift_height must be a finite"):
        PlannerSettings(lift_height=-0.1)


def test_pregrasp_and_lift_have_their_own_tolerance(robot, make_object):
    obj = make_object(JUICE, 0.36, -0.22, 0.6)
    plan = plan_grasp(robot, obj, settings=PlannerSettings(offset_position_tolerance=1e-4,
                                                           offset_orientation_tolerance=1e-3))
    assert plan.success
    back = plan.grasp_pose[:3, 3] - plan.pregrasp_pose[:3, 3]
    np.testing.assert_allclose(back, _backoff(plan, obj) * plan.grasp_pose[:3, 2], atol=1e-4)
    with pytest.raises(InvalidInput, match=r"PlannerSettings.offset_position_tolerance must be "
                                           r"a finite number > 0, got 0"):
        PlannerSettings(offset_position_tolerance=0)


def test_any_serial_arm_plans_with_its_own_gripper(make_object):
    import glob
    import site

    from optgrasp.robot import load_robot

    hits = [h for root in site.getsitepackages() for h in glob.glob(
        f"{root}/cmeel.prefix/share/example-robot-data/robots/panda_description/urdf/panda.urdf")]
    if not hits:
        pytest.skip("example-robot-data's Panda is not installed")
    panda = load_robot(urdf=hits[0], tip="panda_hand_tcp",
                       locked={"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0})
    hand = Gripper(max_opening=0.08, finger_length=0.05, tip_offset=0.005, palm_width=0.06,
                   palm_height=0.2, palm_depth=0.06)
    size = (0.1, 0.05, 0.12)
    obj = make_object(size, 0.5, 0.0, 0.3)
    obj.frame[2, 3] = size[2] / 2                      # the Panda's table is its base plane
    obj.centroid = obj.frame[:3, 3].copy()
    plan = plan_grasp(panda, obj, gripper=hand)
    assert plan.success
    np.testing.assert_allclose(panda.fk(plan.q), plan.grasp_pose, atol=1e-12)
    assert check_grasp(panda, plan, obj.frame, size, hand, table_offset=0.0).ok
    # its collision geometry is meshes: the arm-table check says it was not run, and why
    assert plan.settings["arm_table_check"].startswith("skipped: ")


def test_tall_objects_pay_for_a_top_grasp(robot, make_object):
    plan = plan_grasp(robot, make_object(JUICE, 0.36, -0.22, 0.6),
                      settings=PlannerSettings(refine_all=True))
    w = GraspWeights().gravity
    cands = [plan] + list(plan.alternatives)
    assert {c.family for c in cands} == {"top", "side"}
    for c in cands:
        if c.family == "top":       # approach along gravity: (a . up)^2 = cos^2(tilt)
            assert c.cost_terms["gravity"] >= w * math.cos(math.radians(30)) ** 2 - 1e-12
        else:
            assert c.cost_terms["gravity"] <= w * math.sin(math.radians(30)) ** 2 + 1e-12


def test_every_planned_configuration_keeps_the_arm_above_the_table(robot, juice_plan):
    from optgrasp.collision.geometry import HalfSpace, arm_geometry, plane_clearance

    geom = arm_geometry(robot)
    table = HalfSpace(np.array([0.0, 0.0, 1.0]), -0.75)
    assert juice_plan.settings["arm_table_check"] == "on"
    for c in (juice_plan, *juice_plan.alternatives):
        clear = plane_clearance(geom.shapes, geom.poses([c.q, c.q_pregrasp, c.q_lift]), table)
        assert clear.min() >= PlannerSettings().arm_table_margin


def test_an_arm_margin_nothing_can_keep_is_a_table_collision(robot, make_object):
    plan = plan_grasp(robot, make_object(JUICE, 0.36, -0.22, 0.6),
                      settings=PlannerSettings(arm_table_margin=0.5))
    assert not plan.success
    assert any("collides with the table" in why and "margin 500.0 mm" in why
               for why in plan.reasons.values())


def test_planner_and_trajectory_margins_are_consistent():
    from optgrasp.motion.settings import MotionSettings

    # a grasp at the hand's clearance must pass the trajectory's table check
    assert JUSTINA_GRIPPER.table_clearance > MotionSettings().table_margin
    assert PlannerSettings().arm_table_margin == MotionSettings().arm_table_margin


def test_a_grasp_whose_wrist_dips_to_the_table_is_raised(robot, make_object, monkeypatch):
    from optgrasp.grasp import planner

    size = (0.19, 0.07, 0.24)  # a standing cereal box near the arm: level side grasps only
    obj = make_object(size, 0.33, -0.31, 3.047)
    full_lift = PlannerSettings(min_lift_height=0.10)
    plan = plan_grasp(robot, obj, settings=full_lift)
    assert plan.success and plan.family == "side"
    assert check_grasp(robot, plan, obj.frame, size, JUSTINA_GRIPPER).ok
    # one start per family: the cheapest side start (whose NLP result dips) has no
    # stand-in from a dearer start of the family's grid
    one = PlannerSettings(min_lift_height=0.10, starts_per_family=1)
    assert plan_grasp(robot, obj, settings=one).label == plan.label
    monkeypatch.setattr(planner, "_RAISES", 0)
    low = plan_grasp(robot, obj, settings=one)
    assert not low.success
    assert low.reasons["side"].startswith("collides with the table: right_arm_link6_0 is")
    # with every start: without the raise only a dearer grasp, if any
    other = plan_grasp(robot, obj, settings=full_lift)
    assert not other.success or (other.label != plan.label and other.cost > plan.cost)


def test_a_tall_box_near_the_top_of_the_workspace_is_lifted_less(robot, make_object):
    size = (0.19, 0.07, 0.24)  # a standing cereal box: only a top grasp, 1 m up
    obj = make_object(size, 0.428, -0.212, 1.51)
    plan = plan_grasp(robot, obj)
    assert plan.success and plan.family == "top"
    rise = plan.lift_pose[2, 3] - plan.grasp_pose[2, 3]
    assert rise == pytest.approx(PlannerSettings().min_lift_height, abs=1e-3)
    assert plan.settings["planner"]["lift_height"] == PlannerSettings().min_lift_height
    assert check_grasp(robot, plan, obj.frame, size, JUSTINA_GRIPPER).ok
    # the attempt at the full lift is timed apart from the variants and the retry's own steps
    assert set(plan.timings) == {"variants", "full_lift", "warm_start", "search"}
    assert plan.timings["full_lift"] > 0.0
    assert sum(plan.timings.values()) <= plan.time_s
    full = plan_grasp(robot, obj, settings=PlannerSettings(min_lift_height=0.10))
    assert not full.success and "unreachable" in full.reasons["top"]


def test_grasps_that_put_the_arm_into_the_robot_itself_are_rejected(robot, juice_plan,
                                                                   make_object, monkeypatch):
    from optgrasp.collision.selfcollision import self_contact
    from optgrasp.grasp import limits as limits_module

    assert self_contact(robot, (juice_plan.q, juice_plan.q_pregrasp, juice_plan.q_lift)) == ""
    # a stand-in for the check that finds the chosen posture inside the torso
    chosen = np.asarray(juice_plan.q)

    def inside_when_chosen(self, q, q_pre, q_lift, evaluation=None):
        hit = any(np.allclose(c, chosen, atol=1e-3) for c in (q, q_pre, q_lift))
        return ("the arm would touch the robot itself: right_arm_link5 is 6.7 mm into "
                "torso_link") if hit else ""

    monkeypatch.setattr(limits_module.SelfLimit, "why", inside_when_chosen)
    other = plan_grasp(robot, make_object(JUICE, 0.36, -0.22, 0.6))
    assert not np.allclose(other.q, chosen, atol=1e-3)
    assert any("the arm would touch the robot itself: right_arm_link5 is 6.7 mm into torso"
               in r for r in other.reasons.values()) or other.success


def test_self_contact_names_the_links_of_a_posture_through_the_torso(robot):
    from optgrasp.collision.selfcollision import self_collision, self_contact

    Q = robot.random_q(400, np.random.default_rng(4))
    inside = Q[int(np.argmin(self_collision(robot).distances(Q).distance))]
    assert " mm into " in self_contact(robot, [inside])
    assert self_contact(robot, [inside], margin=-1.0) == ""


def test_a_plan_carries_its_chosen_candidate(juice_plan):
    best = juice_plan.best
    assert best is not None and best.label == juice_plan.label
    np.testing.assert_array_equal(best.q, juice_plan.q)
    assert best.cost == juice_plan.cost


def test_the_limits_answer_with_the_first_one_broken(robot, juice_plan, make_object):
    from optgrasp.collision.obstacles import Obstacles
    from optgrasp.grasp.gripper import JUSTINA_GRIPPER
    from optgrasp.grasp.limits import GraspLimits, SelfLimit, TableLimit
    from optgrasp.grasp.neighbours import NeighbourCheck
    from optgrasp.grasp.target import grasp_target

    class Never:
        def why(self, q, q_pre, q_lift):
            return "never"

    target = grasp_target(make_object(JUICE, 0.36, -0.22, 0.6), None, None)
    q = (juice_plan.q, juice_plan.q_pregrasp, juice_plan.q_lift)
    neighbours = NeighbourCheck(robot, JUSTINA_GRIPPER, Obstacles(), 0.005, 0.005)
    limits = GraspLimits(TableLimit(robot, target, 0.01), neighbours, (SelfLimit(robot),))
    assert limits.why(*q) == ""
    assert GraspLimits(TableLimit(robot, target, 0.01), neighbours, (Never(),)).why(*q) == "never"
    high = GraspLimits(TableLimit(robot, target, 0.5), neighbours, (Never(),))
    assert high.why(*q).startswith("collides with the table: ")  # asked before the others
