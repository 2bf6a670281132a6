from __future__ import annotations

import math
import re

import coal
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.errors import InvalidInput
from optgrasp.motion import MotionLimits, MotionSettings, Waypoint, plan_motion

from .conftest import assert_within_limits as _assert_within_limits

SEEDS = st.integers(0, 2**32 - 1)


def rest_to_rest_time(distance: float, v: float, a: float, j: float) -> float:
    """Time-optimal duration of a 1-DoF jerk-limited rest-to-rest move (closed form)."""
    D = abs(distance)
    if D == 0.0:
        return 0.0

    def ramp(vp: float) -> float:  # time to reach velocity vp from rest
        return vp / a + a / j if vp >= a * a / j else 2.0 * math.sqrt(vp / j)

    if D >= v * ramp(v):
        return D / v + ramp(v)
    vp = 0.5 * a * (-a / j + math.sqrt(a * a / (j * j) + 4.0 * D / a))
    if vp < a * a / j:
        vp = (D * math.sqrt(j) / 2.0) ** (2.0 / 3.0)
    return 2.0 * ramp(vp)


def _pair(robot, seed):
    rng = np.random.default_rng(seed)
    return robot.random_q(2, rng)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 6), st.floats(-1.0, 1.0).filter(lambda x: abs(x) > 1e-3),
       st.sampled_from([False, True]))
def test_single_joint_move_is_time_optimal(robot, joint, fraction, near):
    q0 = robot.mid.copy()
    q1 = q0.copy()
    q1[joint] += fraction * 0.5 * (robot.upper[joint] - robot.lower[joint])
    traj = plan_motion(robot, q0, [Waypoint(q1, near=near)])
    v, a, j = MotionLimits().resolve(robot.velocity_limit, near=near)
    expected = rest_to_rest_time(q1[joint] - q0[joint], v[joint], a[joint], j[joint])
    assert traj.success
    assert traj.duration == pytest.approx(expected, rel=1e-6, abs=1e-9)


def test_analytic_time_cases():
    # reaches v and a: D/v + v/a + a/j
    assert rest_to_rest_time(10.0, 2.0, 4.0, 20.0) == pytest.approx(5.0 + 0.5 + 0.2)
    # short move, neither v nor a reached: 4 (D / 2j)^(1/3)
    assert rest_to_rest_time(0.001, 2.0, 4.0, 20.0) == pytest.approx(4 * (0.001 / 40) ** (1 / 3))


@settings(max_examples=25, deadline=None)
@given(SEEDS, st.floats(0.1, 1.0), st.floats(0.5, 10.0), st.floats(2.0, 80.0))
def test_random_moves_respect_the_limits(robot, seed, vscale, acc, jerk):
    q0, q1 = _pair(robot, seed)
    lim = MotionLimits(velocity_scale=vscale, acceleration=acc, jerk=jerk)
    traj = plan_motion(robot, q0, [q1], settings=MotionSettings(limits=lim))
    # random ends may pass the arm through the torso: the timing is still checked
    assert traj.status in ("ok", "self_collision"), traj.message
    _assert_within_limits(robot, traj)
    t, q, qd = traj.sample(0.01)
    np.testing.assert_allclose(q[0], q0, atol=1e-12)
    np.testing.assert_allclose(q[-1], q1, atol=1e-9)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-9)
    assert t[0] == 0.0 and t[-1] == pytest.approx(traj.duration)


@settings(max_examples=15, deadline=None)
@given(SEEDS)
def test_chained_segments_are_continuous(robot, seed):
    Q = np.random.default_rng(seed).uniform(robot.lower, robot.upper, (4, robot.nq))
    traj = plan_motion(robot, Q[0], Q[1:])
    assert [s.name for s in traj.segments] == ["move1", "move2", "move3"]
    for prev, nxt in zip(traj.segments, traj.segments[1:], strict=False):  # consecutive pairs
        assert nxt.t_start == pytest.approx(prev.t_end)
        np.testing.assert_array_equal(prev.q_to, nxt.q_from)
        eps = 1e-7
        before = traj.states_at([nxt.t_start - eps])
        after = traj.states_at([nxt.t_start + eps])
        np.testing.assert_allclose(before[0], after[0], atol=1e-5)
        np.testing.assert_allclose(before[1], after[1], atol=1e-4)
        np.testing.assert_allclose(traj.states_at([nxt.t_start])[1], 0.0, atol=1e-9)
    t, q, qd = traj.sample(0.002)
    vmax = traj.segments[0].velocity_limit
    assert np.all(np.abs(np.diff(q, axis=0)) <= vmax * 0.002 * (1 + 1e-6) + 1e-12)


def test_planning_is_deterministic(robot, pick_plan, scene_q, table_plane, juice_box):
    runs = [plan_motion(robot, scene_q["home"], pick_plan, table=table_plane, target=juice_box)
            for _ in range(2)]
    a, b = (r.sample(0.01) for r in runs)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert [s.clearance for s in runs[0].segments] == [s.clearance for s in runs[1].segments]


def test_initial_velocity_toward_a_limit_is_reported(robot):
    q0 = robot.mid.copy()
    q0[1] = robot.upper[1] - 0.01
    qd0 = np.zeros(robot.nq)
    qd0[1] = 2.0  # rad/s toward the upper limit: braking overshoots it
    traj = plan_motion(robot, q0, [robot.mid], qd_start=qd0)
    assert not traj.success
    assert traj.status == "joint_limits"
    assert "joint right_arm_j2 reaches" in traj.message
    assert "above its upper limit 1.25" in traj.message
    assert traj.segments[0].status == "joint_limits"


def test_initial_velocity_is_honoured(robot):
    qd0 = np.zeros(robot.nq)
    qd0[0] = 0.5
    traj = plan_motion(robot, robot.mid, [robot.mid + 0.2], qd_start=qd0)
    assert traj.success
    np.testing.assert_allclose(traj.states_at([0.0])[1][0], qd0, atol=1e-12)


def test_zero_length_move(robot):
    traj = plan_motion(robot, robot.mid, [robot.mid])
    assert traj.success and traj.duration == 0.0
    t, q, qd = traj.sample(0.01)
    assert t.tolist() == [0.0]
    np.testing.assert_allclose(q[0], robot.mid)


def test_plan_as_an_array(robot):
    Q = np.stack([robot.mid + 0.1, robot.mid - 0.1])
    assert [s.name for s in plan_motion(robot, robot.mid, Q).segments] == ["move1", "move2"]


# ---- bad input --------------------------------------------------------------------------

def test_q_start_with_nan(robot):
    q = robot.mid.copy()
    q[3] = np.nan
    with pytest.raises(InvalidInput, match="q_start contains NaN or inf at \\['right_arm_j4'\\]"):
        plan_motion(robot, q, [robot.mid])


def test_q_start_outside_the_limits(robot):
    q = robot.mid.copy()
    q[1] = 1.4
    with pytest.raises(InvalidInput, match="q_start: joint right_arm_j2 = 1.4 rad is outside "
                                           "its limits \\[-0.21, 1.25\\]"):
        plan_motion(robot, q, [robot.mid])


def test_sequence_configuration_outside_the_limits(robot):
    q = robot.mid.copy()
    q[6] = -2.0
    with pytest.raises(InvalidInput, match="plan\\[1\\]: joint right_arm_j7 = -2 rad is outside"):
        plan_motion(robot, robot.mid, [robot.mid, q])


def test_wrong_shapes_and_types(robot):
    with pytest.raises(InvalidInput, match="plan\\[0\\] must have shape \\(7,\\)"):
        plan_motion(robot, robot.mid, [np.zeros(6)])
    with pytest.raises(InvalidInput, match="plan is an empty sequence"):
        plan_motion(robot, robot.mid, [])
    with pytest.raises(InvalidInput, match="plan must be a grasp plan .* got int"):
        plan_motion(robot, robot.mid, 5)
    with pytest.raises(InvalidInput, match="qd_start contains NaN"):
        plan_motion(robot, robot.mid, [robot.mid], qd_start=np.full(7, np.nan))
    with pytest.raises(InvalidInput, match="settings must be a MotionSettings, got dict"):
        plan_motion(robot, robot.mid, [robot.mid], settings={})
    with pytest.raises(InvalidInput, match="q_retreat applies to a grasp plan"):
        plan_motion(robot, robot.mid, [robot.mid], q_retreat=robot.mid)


def test_bad_waypoints(robot):
    with pytest.raises(InvalidInput, match="plan\\[0\\].object_shapes must be 'all', 'arm' or "
                                           "'none', got 'fingers'"):
        plan_motion(robot, robot.mid, [Waypoint(robot.mid, object_shapes="fingers")])
    with pytest.raises(InvalidInput, match="plan\\[0\\].hold must be a duration >= 0"):
        plan_motion(robot, robot.mid, [Waypoint(robot.mid, hold=-1.0)])
    with pytest.raises(InvalidInput, match="hold segment 'wait' must start at rest at its own"):
        plan_motion(robot, robot.mid, [Waypoint(robot.mid + 0.1, name="wait", hold=1.0)])


@pytest.mark.parametrize("dt", [0.0, -0.01, float("nan"), float("inf"), "0.01", None, True])
def test_sample_bad_dt(robot, dt):
    traj = plan_motion(robot, robot.mid, [robot.mid + 0.1])
    with pytest.raises(InvalidInput, match="dt must be a finite time step > 0 \\(s\\), got"):
        traj.sample(dt)


def test_sample_too_many_points(robot):
    traj = plan_motion(robot, robot.mid, [robot.mid + 0.1])
    with pytest.raises(InvalidInput, match="more than 10000000"):
        traj.sample(1e-12)


def test_states_outside_the_trajectory(robot):
    traj = plan_motion(robot, robot.mid, [robot.mid + 0.1])
    with pytest.raises(InvalidInput, match="times must lie in \\[0, "):
        traj.states_at([-0.5])
    with pytest.raises(InvalidInput, match="times must be finite, got \\[nan\\]"):
        traj.states_at([np.nan])
    with pytest.raises(InvalidInput, match="no segment 'lift'; segments: \\['move1'\\]"):
        traj.segment("lift")


def test_ruckig_failure_is_a_status(robot):
    qd0 = np.full(robot.nq, 1e6)  # far beyond any limit
    traj = plan_motion(robot, robot.mid, [robot.mid + 0.3, robot.mid], qd_start=qd0)
    assert traj.status == "ruckig_error" and not traj.success
    assert traj.message.startswith("segment 'move1': ruckig found no trajectory ([ruckig] error")
    assert traj.segments == () and traj.duration == 0.0
    with pytest.raises(InvalidInput, match="the trajectory has no segments to sample"):
        traj.sample(0.01)


def test_failure_in_a_later_segment_keeps_the_earlier_ones(robot):
    lim = MotionLimits(jerk=1e-300)
    traj = plan_motion(robot, robot.mid, [Waypoint(robot.mid, hold=0.5), robot.mid + 0.3],
                       settings=MotionSettings(limits=lim))
    assert traj.status == "ruckig_error"
    assert "segment 'move2'" in traj.message
    assert [s.name for s in traj.segments] == ["move1"]


@settings(max_examples=20, deadline=None)
@given(SEEDS)
def test_moves_to_the_joint_limits_stay_inside_them(robot, seed):
    rng = np.random.default_rng(seed)
    q0 = robot.random_q(1, rng)[0]
    corner = np.where(rng.random(robot.nq) < 0.5, robot.upper, robot.lower)
    traj = plan_motion(robot, q0, [corner, q0])
    assert traj.status in ("ok", "self_collision"), traj.message  # corners may hit the torso
    t, q, qd = traj.sample(0.005)
    # a driver rejects any sample outside [lower, upper]: no tolerance here
    assert np.all(q >= robot.lower) and np.all(q <= robot.upper)
    np.testing.assert_array_equal(traj.states_at([traj.segments[0].t_end])[0][0], corner)


def test_configurations_at_the_limits_pass_and_just_beyond_fail(robot):
    assert plan_motion(robot, robot.upper.copy(), [robot.lower.copy()]).success
    q = robot.upper.copy()
    q[0] += 1e-12
    with pytest.raises(InvalidInput, match="q_start: joint right_arm_j1 = 1.47 rad is outside"):
        plan_motion(robot, q, [robot.mid])


def test_via_configurations_come_first_at_rest(robot, pick_plan):
    ready = np.array([-0.9, 0.2, 0.3, 2.0, 0.0, 0.5, 0.0])
    tr = plan_motion(robot, np.zeros(7), pick_plan, via=[Waypoint(ready, "ready")])
    assert tr.success, tr.message
    names = [s.name for s in tr.segments]
    assert names == ["ready", "approach", "grasp", "close", "lift", "retreat"]
    # everything next to the object or carrying it runs at the slow limits
    assert [s.name for s in tr.segments if s.near] == ["grasp", "lift", "retreat"]
    np.testing.assert_allclose(tr.segment("ready").q_to, ready)
    np.testing.assert_allclose(tr.segment("approach").q_from, ready)
    _, _, qd = tr.states_at([tr.segment("ready").t_end])
    np.testing.assert_allclose(qd, 0.0, atol=1e-9)
    unnamed = plan_motion(robot, np.zeros(7), pick_plan, via=[ready, ready * 0.5])
    assert [s.name for s in unnamed.segments[:2]] == ["via1", "via2"]


def test_bad_via(robot, pick_plan):
    beyond = np.zeros(7)
    beyond[3] = 2.5
    with pytest.raises(InvalidInput, match=r"via\[0\]: joint right_arm_j4 = 2.5 rad is outside"):
        plan_motion(robot, np.zeros(7), pick_plan, via=[beyond])
    with pytest.raises(InvalidInput, match="via must be a sequence of configurations, got str"):
        plan_motion(robot, np.zeros(7), pick_plan, via="ready")


def test_arm_links_keep_their_own_table_margin(robot, scene_q, pick_plan, table_plane):
    assert plan_motion(robot, scene_q["home"], pick_plan, table=table_plane).success
    far = plan_motion(robot, scene_q["home"], pick_plan, table=table_plane,
                      settings=MotionSettings(arm_table_margin=0.5))
    assert far.status == "table_collision"
    assert "right_arm_link" in far.message and far.message.endswith("(margin 500.0 mm)")
    with pytest.raises(InvalidInput, match="arm_table_margin"):
        MotionSettings(arm_table_margin=-0.01)


def _torso_posture(robot):
    """A configuration (rad) with the arm's wrist inside the torso, found by sampling and
    confirmed with coal straight on the two shapes."""
    full = robot.full_model
    geom = pin.buildGeomFromUrdf(full, str(robot.urdf), pin.COLLISION)
    data, gdata = full.createData(), geom.createData()
    a, b = geom.getGeometryId("right_arm_link5_0"), geom.getGeometryId("torso_link_0")
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    req.enable_signed_distance = True
    for q in robot.random_q(400, np.random.default_rng(4)):
        qf = pin.neutral(full)
        for name, v in zip(robot.joint_names, q, strict=True):
            qf[full.joints[full.getJointId(name)].idx_q] = v
        pin.updateGeometryPlacements(full, data, geom, gdata, qf)
        Ta, Tb = gdata.oMg[a], gdata.oMg[b]
        d = coal.distance(geom.geometryObjects[a].geometry,
                          coal.Transform3s(Ta.rotation, Ta.translation),
                          geom.geometryObjects[b].geometry,
                          coal.Transform3s(Tb.rotation, Tb.translation), req, res)
        if d < -0.005:
            return q
    raise AssertionError("no posture through the torso in the samples")


def test_a_move_through_the_torso_is_a_self_collision(robot):
    q_in = _torso_posture(robot)
    ready = np.array([-0.9, 0.2, 0.3, 2.0, 0.0, 0.5, 0.0])
    traj = plan_motion(robot, ready, [q_in])
    assert traj.status == "self_collision"
    assert re.fullmatch(r"segment 'move1': \S+ is \d+\.\d mm into \S+ at t = \d+\.\d{3} s",
                        traj.message), traj.message
    seg = traj.segments[0]
    assert seg.clearance.self_distance < 0.0 and "/" in seg.clearance.self_pair
    # a short move near the ready posture passes the same check
    ok = plan_motion(robot, ready, [ready + 0.05])
    assert ok.status == "ok" and ok.segments[0].clearance.self_distance >= 0.002
