from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.errors import InvalidInput
from optgrasp.motion import MotionLimits, MotionSettings, Waypoint, plan_motion

from .conftest import POSES, FakeObject, assert_within_limits

PICK = ["approach", "grasp", "close", "lift", "retreat"]


def test_scene_poses(robot, scene_q):
    for name, T in POSES.items():
        assert robot.within_limits(scene_q[name])
        np.testing.assert_allclose(robot.fk(scene_q[name]), T, atol=2e-5)


def test_pick_segments_limits_and_gripper(robot, pick_plan, scene_q):
    s = MotionSettings(gripper_time=0.7, open_width=0.09, close_width=0.02)
    traj = plan_motion(robot, scene_q["home"], pick_plan, settings=s)
    assert traj.success and traj.settings is s
    assert [seg.name for seg in traj.segments] == PICK
    far = traj.segment("approach").velocity_limit
    for name in ("grasp", "lift"):
        assert traj.segment(name).near
        np.testing.assert_allclose(traj.segment(name).velocity_limit, 0.3 * far)
    close = traj.segment("close")
    assert close.is_hold and close.duration == 0.7
    np.testing.assert_array_equal(close.q_from, scene_q["grasp"])
    events = traj.gripper_events()
    assert [(c.action, c.width) for _, c in events] == [("open", 0.09), ("close", 0.02)]
    assert events[0][0] == 0.0 and events[1][0] == pytest.approx(close.t_start)
    t, q, qd = traj.sample(0.01)
    still = (t > close.t_start) & (t < close.t_end)
    assert still.sum() >= 60
    np.testing.assert_allclose(q[still], scene_q["grasp"][None].repeat(still.sum(), 0))
    assert np.all(qd[still] == 0.0)
    np.testing.assert_allclose(q[-1], scene_q["retreat"], atol=1e-9)
    assert traj.duration == pytest.approx(sum(seg.duration for seg in traj.segments))
    # no scene: only the arm against the robot itself is checked
    assert all(seg.clearance.table is None and seg.clearance.target is None
               and seg.clearance.self_distance is not None for seg in traj.segments)
    assert all(seg.clearance.table is None and seg.clearance.target is None
               for seg in traj.segments)


def test_slower_near_the_object(robot, pick_plan, scene_q):
    fast = plan_motion(robot, scene_q["home"], pick_plan)
    slow = plan_motion(robot, scene_q["home"], pick_plan,
                       settings=MotionSettings(limits=MotionLimits(near_scale=0.1)))
    # v, a and j all scaled by 1/3: at least the jerk-bound factor 3^(1/3)
    for name in ("grasp", "lift"):
        assert slow.segment(name).duration > 3 ** (1 / 3) * fast.segment(name).duration
    assert slow.segment("approach").duration == pytest.approx(fast.segment("approach").duration)


def test_retreat_defaults_to_the_pregrasp(robot, pick_plan, scene_q):
    plan = dataclasses.replace(pick_plan, q_retreat=None)
    traj = plan_motion(robot, scene_q["home"], plan)
    np.testing.assert_array_equal(traj.segment("retreat").q_to, scene_q["pregrasp"])
    traj = plan_motion(robot, scene_q["home"], plan, q_retreat=scene_q["home"])
    np.testing.assert_array_equal(traj.segment("retreat").q_to, scene_q["home"])


def test_clear_pick_reports_clearances(robot, pick_plan, scene_q, table_plane, juice_box):
    traj = plan_motion(robot, scene_q["home"], pick_plan, table=table_plane, target=juice_box)
    assert traj.success, traj.message
    assert traj.check_time_s > 0.0
    for seg in traj.segments:
        c = seg.clearance
        assert c.table is not None and c.table >= traj.settings.table_margin
        # default check step 0.02 rad: the arm's points move under 2 x 2 cm between samples
        assert (c.resolution == 0.0) == seg.is_hold and c.resolution < 0.02
        assert 0.0 <= c.table_time <= seg.duration
    for name in ("approach", "grasp", "close"):
        assert traj.segment(name).clearance.target >= traj.settings.object_margin
    for name in ("lift", "retreat"):  # the object is in the hand
        assert traj.segment(name).clearance.target is None
    assert traj.segment("retreat").clearance.table_shape == "carried_object"


def test_fingers_may_reach_around_the_object_only_near_it(robot, pick_plan, scene_q,
                                                           table_plane, juice_box):
    # a box wider than the open gripper's inner gap puts the fingers inside it
    wide = FakeObject(juice_box.frame, np.array([0.06, 0.095, 0.10]))
    traj = plan_motion(robot, scene_q["home"], pick_plan, table=table_plane, target=wide)
    grasp = traj.segment("grasp").clearance
    assert grasp.target >= traj.settings.object_margin
    assert "finger" not in grasp.target_shape
    strict = plan_motion(robot, scene_q["pregrasp"], [scene_q["grasp"]], target=wide)
    assert strict.status == "object_collision"
    assert "finger" in strict.segments[0].clearance.target_shape
    assert strict.segments[0].clearance.target < 0.0


def test_hanging_start_sweeps_through_the_table(robot, pick_plan, table_box, juice_box):
    traj = plan_motion(robot, np.zeros(robot.nq), pick_plan, table=table_box, target=juice_box)
    assert traj.status == "table_collision"
    assert traj.message.startswith("segment 'approach': right_")
    assert "from the table" in traj.message
    assert traj.segment("approach").clearance.table < 0.0
    assert [s.status for s in traj.segments[1:]] == ["ok"] * 4


def test_links_below_an_infinite_table_plane(robot, table_plane):
    # hanging posture: the hand is at z = 0.47 m, under the 0.75 m plane
    traj = plan_motion(robot, np.zeros(robot.nq), [np.zeros(robot.nq)], table=table_plane)
    assert traj.status == "table_collision"
    assert traj.segments[0].clearance.table < -0.2


def test_moving_through_the_object(robot, scene_q, juice_box):
    wp = [Waypoint(scene_q["grasp"], name="through")]
    traj = plan_motion(robot, scene_q["pregrasp"], wp, target=juice_box)
    assert traj.status == "object_collision"
    assert traj.message.startswith("segment 'through': right_finger")


def test_retreat_to_the_pregrasp_puts_the_object_on_the_table(robot, pick_plan, scene_q,
                                                              table_plane, juice_box):
    # side grasp: the pre-grasp is at the grasp's height, the carried box meets the table
    plan = dataclasses.replace(pick_plan, q_retreat=None)
    traj = plan_motion(robot, scene_q["home"], plan, table=table_plane, target=juice_box)
    assert traj.status == "table_collision"
    assert "segment 'retreat': carried_object" in traj.message


def test_failed_plan_is_rejected(robot, pick_plan, scene_q):
    with pytest.raises(InvalidInput, match="plan.success is False"):
        plan_motion(robot, scene_q["home"], dataclasses.replace(pick_plan, success=False))


def test_plan_without_lift(robot, scene_q):
    @dataclasses.dataclass
    class NoLift:
        q_pregrasp: np.ndarray
        q: np.ndarray
        q_lift: np.ndarray | None = None

    with pytest.raises(InvalidInput, match="plan has no q_lift"):
        plan_motion(robot, scene_q["home"], NoLift(scene_q["pregrasp"], scene_q["grasp"]))


def test_plan_configuration_outside_the_limits(robot, pick_plan, scene_q):
    bad = scene_q["grasp"].copy()
    bad[3] = 2.5
    with pytest.raises(InvalidInput, match="plan.q: joint right_arm_j4 = 2.5 rad is outside "
                                           "its limits \\[-1.15, 2.15\\]"):
        plan_motion(robot, scene_q["home"], dataclasses.replace(pick_plan, q=bad))


def test_bad_scene(robot, pick_plan, scene_q):
    with pytest.raises(InvalidInput, match="table normal must be a finite unit 3-vector"):
        plan_motion(robot, scene_q["home"], pick_plan, table=((0, 0, 3.0), -0.75))
    with pytest.raises(InvalidInput, match="target must have .frame and .extents"):
        plan_motion(robot, scene_q["home"], pick_plan, target="box")


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_pick_from_random_starts_respects_the_limits(robot, pick_plan, table_plane, juice_box,
                                                     seed):
    q0 = robot.random_q(1, np.random.default_rng(seed))[0]
    traj = plan_motion(robot, q0, pick_plan, table=table_plane, target=juice_box)
    assert [s.name for s in traj.segments] == PICK
    assert traj.status in ("ok", "table_collision", "object_collision")
    # everything after the approach starts from the same pre-grasp: independent of q0
    assert all(s.status == "ok" for s in traj.segments[1:])
    assert_within_limits(robot, traj, dt=0.01)
    t, q, qd = traj.sample(0.01)
    np.testing.assert_allclose(q[0], q0, atol=1e-12)
    assert np.all(np.abs(np.diff(q, axis=0)) <= 0.01 * traj.segments[0].velocity_limit + 1e-9)
