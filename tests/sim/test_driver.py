import dataclasses
import math

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from optgrasp.errors import InvalidInput  # noqa: E402
from optgrasp.hardware.arm import GripperError  # noqa: E402
from optgrasp.hardware.samples import GripperState, ServoHealth, StopReport  # noqa: E402
from optgrasp.hardware.servo_map import load_servo_map  # noqa: E402
from optgrasp.hardware.servos import rad_to_ticks  # noqa: E402
from optgrasp.pipeline import FINGER_TRAVEL  # noqa: E402
from optgrasp.robot import load_robot  # noqa: E402
from optgrasp.sim.driver import FingerFault, SimArm  # noqa: E402
from optgrasp.sim.scene import build_scene, finger_angle, place_object, reset  # noqa: E402
from optgrasp.sim.trial import Q_REST  # noqa: E402

ROBOT = load_robot()
SIM = build_scene(ROBOT, "milk drink")
SMAP = load_servo_map()
G = SMAP.gripper
FINGER_IDS = tuple(f.id for f in G.servos)
Q_GOAL = np.array([-0.6, 0.2, 0.2, 1.2, 0.0, 0.4, 0.0])


@pytest.fixture()
def arm():
    place_object(SIM, 0.45, -0.30, 0.0)
    reset(SIM, Q_REST)
    return SimArm(SIM)


def smooth(q0, q1, duration: float, rate: float = 100.0):
    """A cosine blend from q0 to q1 (rad) sampled at ``rate`` Hz: t, q, qd."""
    t = np.linspace(0.0, duration, int(round(duration * rate)) + 1)
    s = 0.5 - 0.5 * np.cos(np.pi * t / duration)
    sd = 0.5 * np.pi / duration * np.sin(np.pi * t / duration)
    d = np.asarray(q1) - np.asarray(q0)
    return t, np.asarray(q0) + np.outer(s, d), np.outer(sd, d)


def test_a_short_trajectory_is_tracked_in_simulated_time(arm):
    t, q, qd = smooth(SIM.arm_q(), Q_GOAL, 2.0)
    t0 = SIM.data.time
    rep = arm.execute_samples(t, q, qd, rate_hz=100.0)
    assert rep.ok and rep.status == "completed" and rep.error is None and rep.stop_action is None
    assert rep.n_samples == rep.n_sent == len(t)
    # simulated timing: the samples span 2 s of physics, at the commanded rate, never late
    assert SIM.data.time - t0 == pytest.approx(2.0, abs=1e-9)
    assert rep.duration_s == pytest.approx(2.0)
    assert rep.achieved_rate_hz == 100.0 and rep.deadline_misses == 0
    assert rep.cycle_median_s == pytest.approx(0.01) and rep.max_lateness_s < SIM.model.opt.timestep
    assert rep.following_error_max.shape == (7,)
    assert rep.following_error_max.max() < 0.05
    assert np.all(rep.following_error_rms <= rep.following_error_max)
    assert arm.track_error == pytest.approx(rep.following_error_max.max())
    arm.wait(0.5)
    state = arm.read_state()
    np.testing.assert_allclose(state.q, Q_GOAL, atol=0.01)
    assert state.time_s == pytest.approx(SIM.data.time)
    assert np.all(np.abs(state.load) <= 1.0) and np.abs(state.qd).max() < 0.05


def test_the_set_point_is_held_between_samples(arm):
    # two samples 0.5 s apart: the first set point is held until the second is sent
    q0 = SIM.arm_q()
    q1 = q0 + np.array([0.0, 0.0, 0.0, 0.05, 0.0, 0.0, 0.0])
    rep = arm.execute_samples([0.0, 0.5], [q1, q1])
    assert rep.rate_hz == pytest.approx(2.0)  # from the sample times, as ArmDriver does
    assert abs(SIM.arm_q()[3] - q1[3]) < 0.005  # reached during the 0.5 s hold
    np.testing.assert_array_equal(SIM.data.ctrl[SIM.arm_act], q1)


def test_gripper_open_and_close_move_the_fingers(arm):
    closed, opened = finger_angle(0.0), finger_angle(0.10)
    arm.close_gripper()
    arm.wait(0.5)
    np.testing.assert_allclose(SIM.data.qpos[SIM.finger_qpos], closed, atol=0.02)
    arm.open_gripper()
    arm.wait(0.5)
    np.testing.assert_allclose(SIM.data.qpos[SIM.finger_qpos], opened, atol=0.02)


def _goal_ticks(angle: float) -> dict[int, int]:
    return {f.id: int(rad_to_ticks(angle, f.direction, f.zero_ticks)) for f in G.servos}


def test_the_gripper_reads_back_in_the_servo_maps_frame(arm):
    # right after the command the fingers are still open; the goal registers hold the
    # same ticks the real driver writes for the map's closed angle
    before = arm.close_gripper()
    assert isinstance(before, GripperState) and before.ok
    assert set(before.angle) == set(FINGER_IDS)
    assert before.goal_ticks == _goal_ticks(G.closed_rad)
    assert all(before.torque_on.values())
    np.testing.assert_allclose(list(before.angle.values()), G.open_rad, atol=1e-6)
    assert [s.role for s in before.servos] == ["gripper", "gripper"]
    arm.wait(0.5)
    after = arm.read_gripper()
    np.testing.assert_allclose(SIM.data.qpos[SIM.finger_qpos], finger_angle(0.0), atol=0.02)
    np.testing.assert_allclose(list(after.angle.values()), G.closed_rad, atol=0.03)
    # the measured gap: closed on nothing, the fingertips meet
    assert before.width == pytest.approx(0.10, abs=1e-6) and after.width < 0.003
    opened = arm.open_gripper()
    assert opened.goal_ticks == _goal_ticks(G.open_rad)
    arm.wait(0.5)
    np.testing.assert_allclose(list(arm.read_gripper().angle.values()), G.open_rad, atol=0.03)
    assert arm.read_gripper().width == pytest.approx(0.10, abs=0.003)


@pytest.fixture()
def weightless():
    """The scene without gravity for one test: an object left between the fingers stays."""
    g = SIM.model.opt.gravity.copy()
    SIM.model.opt.gravity[:] = 0.0
    yield
    SIM.model.opt.gravity[:] = g


def _object_between_the_fingers() -> None:
    """The milk drink (6.5 cm across) upright between the open fingertips, at rest."""
    ids = [mujoco.mj_name2id(SIM.model, mujoco.mjtObj.mjOBJ_BODY, b)
           for b in ("right_finger_a", "right_finger_b")]
    geoms = [g for g in range(SIM.model.ngeom) if SIM.model.geom_bodyid[g] in ids]
    mid = SIM.data.geom_xpos[geoms].mean(axis=0)
    a = SIM.object_qpos
    SIM.data.qpos[a:a + 3] = mid - [0.0, 0.0, 0.03]  # clear of the palm
    SIM.data.qpos[a + 3:a + 7] = (1.0, 0.0, 0.0, 0.0)
    mujoco.mj_forward(SIM.model, SIM.data)


def test_fingers_blocked_by_an_object_stop_at_its_width(arm, weightless):
    # the evidence pick needs of a grasp: every finger travelled toward closed (more than
    # FINGER_TRAVEL) and stopped at the object's faces, far from the closed angle
    _object_between_the_fingers()
    before = arm.close_gripper()
    arm.wait(0.5)
    after = arm.read_gripper()
    at_faces = arm._to_map(finger_angle(SIM.object_size[0]))  # 6.5 cm diameter
    assert after.ok
    assert after.width == pytest.approx(SIM.object_size[0], abs=0.004)  # measured across it
    for sid in FINGER_IDS:
        assert after.angle[sid] == pytest.approx(at_faces, abs=0.03)
        assert before.angle[sid] - after.angle[sid] > 4 * FINGER_TRAVEL
        assert after.angle[sid] - G.closed_rad > 4 * FINGER_TRAVEL


def test_a_stalled_finger_takes_its_goal_but_does_not_move(arm):
    arm.inject(FINGER_IDS[0], "stall")
    before = arm.close_gripper()  # no error: the goal is taken
    assert before.ok and before.goal_ticks == _goal_ticks(G.closed_rad)
    arm.wait(0.5)
    after = arm.read_gripper()
    assert after.angle[FINGER_IDS[0]] == pytest.approx(G.open_rad, abs=0.01)
    assert after.angle[FINGER_IDS[1]] == pytest.approx(G.closed_rad, abs=0.03)
    arm.clear_faults()
    arm.close_gripper()
    arm.wait(0.5)
    assert arm.read_gripper().angle[FINGER_IDS[0]] == pytest.approx(G.closed_rad, abs=0.03)


def test_a_finger_stalled_while_moving_stops_where_it_is(arm):
    arm.close_gripper()
    arm.wait(0.15)  # on its way
    arm.inject(FINGER_IDS[0], FingerFault.STALL)
    where = arm.read_gripper().angle[FINGER_IDS[0]]
    assert G.closed_rad + 0.1 < where < G.open_rad - 0.1
    arm.wait(0.5)
    after = arm.read_gripper()
    assert after.angle[FINGER_IDS[0]] == pytest.approx(where, abs=0.02)
    assert after.angle[FINGER_IDS[1]] == pytest.approx(G.closed_rad, abs=0.03)


def test_a_finger_that_ignores_its_goals_is_a_gripper_error(arm):
    arm.inject(FINGER_IDS[1], FingerFault.IGNORE_GOALS)
    with pytest.raises(GripperError, match=rf"gripper: servo ID\(s\) \[{FINGER_IDS[1]}\] "
                                           r"answered but did not take the goal") as err:
        arm.close_gripper()
    assert err.value.state.ok
    assert err.value.state.goal_ticks[FINGER_IDS[1]] == _goal_ticks(G.open_rad)[FINGER_IDS[1]]
    arm.wait(0.5)
    assert arm.read_gripper().angle[FINGER_IDS[1]] == pytest.approx(G.open_rad, abs=0.01)


def test_a_dead_finger_does_not_answer(arm):
    dead, alive = FINGER_IDS
    arm.inject(dead, FingerFault.DEAD)
    with pytest.raises(GripperError, match=rf"gripper: ID {dead} \(gripper\) no_reply") as err:
        arm.close_gripper()
    state = err.value.state
    assert not state.ok and set(state.angle) == {alive} and state.width is None
    assert [s.health for s in state.servos] == [ServoHealth.NO_REPLY, ServoHealth.OK]
    arm.wait(0.5)
    assert arm.read_gripper().angle[alive] == pytest.approx(G.closed_rad, abs=0.03)
    assert SIM.data.qpos[SIM.finger_qpos[0]] == pytest.approx(finger_angle(0.10), abs=0.01)
    rep = arm.stop()  # every servo but the dead one confirms
    assert rep.action == "torque_off" and rep.unconfirmed == (dead,)
    assert set(rep.confirmed) == set(SMAP.models()) - {dead}


def test_finger_faults_and_servo_maps_are_checked(arm):
    with pytest.raises(InvalidInput, match=r"unknown finger fault 'melt'; known: \['dead', "
                                           r"'ignore_goals', 'stall'\]"):
        arm.inject(FINGER_IDS[0], "melt")
    with pytest.raises(InvalidInput, match=r"servo ID 5 is not a finger servo; fingers: \[9, 10\]"):
        arm.inject(5, "stall")
    with pytest.raises(InvalidInput, match="servo_map must be a ServoMap, got dict"):
        SimArm(SIM, servo_map={})
    one = dataclasses.replace(SMAP, gripper=dataclasses.replace(G, servos=G.servos[:1]))
    with pytest.raises(InvalidInput, match=r"has 1 finger servo\(s\), the scene's gripper "
                                           r"has 2 fingers"):
        SimArm(SIM, servo_map=one)
    short = dataclasses.replace(SMAP, joints=SMAP.joints[:6])
    with pytest.raises(InvalidInput, match=r"has joints \[.*\], the scene's arm has"):
        SimArm(SIM, servo_map=short)


def test_stop_holds_the_measured_position_or_drops_the_torque(arm):
    t, q, qd = smooth(SIM.arm_q(), Q_GOAL, 1.0)
    arm.execute_samples(t[:60], q[:60], qd[:60])  # stopped mid-move
    rep = arm.stop(torque_off=False)
    joints = {j.id for j in SMAP.joints} | {j.slave.id for j in SMAP.joints if j.slave}
    assert isinstance(rep, StopReport) and rep.action == "hold" and rep.unconfirmed == ()
    assert set(rep.confirmed) == joints
    held = SIM.arm_q()
    np.testing.assert_allclose(SIM.data.ctrl[SIM.arm_act], held)
    arm.wait(0.5)
    np.testing.assert_allclose(SIM.arm_q(), held, atol=0.02)
    rep = arm.stop()
    assert rep.action == "torque_off" and set(rep.confirmed) == set(SMAP.models())
    assert not arm.torque_enabled
    arm.wait(0.05)
    assert np.all(SIM.data.actuator_force == 0.0)
    arm.wait(0.5)
    assert np.abs(SIM.arm_q() - held).max() > 0.05  # nothing holds the arm up
    assert not any(arm.read_gripper().torque_on.values())
    # a hold asked of an arm without torque is not confirmed as a hold
    assert arm.stop(torque_off=False).action == "torque_off" and not arm.torque_enabled
    assert SimArm(SIM).torque_enabled  # a new driver is a new connect(): actuation on again


def test_wait_advances_simulated_time_only(arm):
    t0 = SIM.data.time
    arm.wait(0.25)
    assert SIM.data.time - t0 == pytest.approx(0.25, abs=1e-9)
    arm.wait(0)
    assert SIM.data.time - t0 == pytest.approx(0.25, abs=1e-9)
    arm.wait(0.003)  # rounded up to whole 2 ms timesteps
    assert SIM.data.time - t0 == pytest.approx(0.254, abs=1e-9)


def test_bad_inputs_raise_with_a_clear_message(arm):
    q0 = SIM.arm_q()
    for bad in (-1.0, math.nan, math.inf, "1", None):
        with pytest.raises(InvalidInput, match=r"wait needs a finite duration >= 0 \(s\), got "):
            arm.wait(bad)
    far = q0 + np.array([0.3, 0, 0, 0, 0, 0, 0])
    with pytest.raises(InvalidInput, match=r"trajectory starts 0.3000 rad away from the measured "
                                           r"position of joint right_arm_j1 \(tolerance 0.1 rad\)"):
        arm.execute_samples([0.0, 0.01], [far, far])
    out = q0.copy()
    out[1] = -1.0
    with pytest.raises(InvalidInput, match=r"sample 1: joint right_arm_j2 = -1 rad is outside "
                                           r"its limits"):
        arm.execute_samples([0.0, 0.01], [q0, out])
    with pytest.raises(InvalidInput, match=r"time step t\[1\] - t\[0\] = 0 s must be > 0"):
        arm.execute_samples([0.0, 0.0], [q0, q0])
    with pytest.raises(InvalidInput, match=r"q must have shape \(2, 7\), got \(2, 3\)"):
        arm.execute_samples([0.0, 0.01], np.zeros((2, 3)))
    with pytest.raises(InvalidInput, match="rate_hz must be a finite positive number, got 0"):
        arm.execute_samples([0.0, 0.01], [q0, q0], rate_hz=0)
    with pytest.raises(InvalidInput, match="on_error must be one of .* got 'explode'"):
        arm.execute_samples([0.0, 0.01], [q0, q0], on_error="explode")
    slow = SimArm(SIM, velocity_limit=np.full(7, 0.1))
    step = q0 + np.array([0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0])
    with pytest.raises(InvalidInput, match=r"sample 0: joint right_arm_j4 moves at 1 rad/s "
                                           r"\(between samples\), above its velocity limit 0.1"):
        slow.execute_samples([0.0, 0.01], [q0, step])
    with pytest.raises(InvalidInput, match="sim must be a SimScene, got NoneType"):
        SimArm(None)
    with pytest.raises(InvalidInput, match=r"open_width must be a gripper width in \[0, 0.1\] m, "
                                           r"got 0.2"):
        SimArm(SIM, open_width=0.2)
    with pytest.raises(InvalidInput, match="close_width 0.08 m is wider than open_width 0.05 m"):
        SimArm(SIM, open_width=0.05, close_width=0.08)
    with pytest.raises(InvalidInput, match=r"velocity_limit must be 7 positive values"):
        SimArm(SIM, velocity_limit=[1.0, 2.0])
    with pytest.raises(InvalidInput, match=r"q: joint right_arm_j2 = -1 rad is outside its limits"):
        arm.send(out)
    np.testing.assert_array_equal(SIM.data.ctrl[SIM.arm_act], q0)  # nothing was sent


def test_a_sample_a_rounding_error_beyond_a_limit_is_the_limit(arm):
    # a segment ending exactly at a limit can sample its end 2e-16 rad beyond it
    q0 = SIM.arm_q()
    lo = arm.lower[1]
    edge = q0.copy()
    edge[1] = lo - 2e-16
    assert edge[1] < lo
    rep = arm.execute_samples([0.0, 0.5], [q0, edge])
    assert rep.ok and SIM.data.ctrl[SIM.arm_act[1]] == lo
    edge[1] = lo - 1e-6
    with pytest.raises(InvalidInput, match=r"sample 1: joint right_arm_j2 = -0.210001 rad is "
                                           r"outside its limits \[-0.21, 1.25\]"):
        arm.execute_samples([0.0, 0.5], [SIM.arm_q(), edge])
    with pytest.raises(InvalidInput, match=r"q: joint right_arm_j2 = -0.210001 rad is outside"):
        arm.send(edge)


def test_a_refused_start_is_remembered(arm):
    far = SIM.arm_q() + np.array([0.0, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0])
    with pytest.raises(InvalidInput) as err:
        arm.execute_samples([0.0, 0.01], [far, far])
    assert arm.refused == str(err.value)
    assert arm.refused.startswith("trajectory starts 0.2000 rad away")
    q0 = SIM.arm_q()
    assert arm.execute_samples([0.0, 0.01], [q0, q0]).ok and arm.refused is None


def test_the_servo_damping_acts_on_the_error_so_moves_do_not_lag(arm):
    # without the velocity lead, MuJoCo's damping on the joint velocity makes the arm trail
    # a move by kv / kp seconds of it (0.04 s); with it, only the dynamics are left
    start = SIM.arm_q()
    t, q, qd = smooth(start, Q_GOAL, 1.0)
    led = arm.execute_samples(t, q, qd, rate_hz=100.0).following_error_max.max()
    arm.wait(0.5)
    t, q, _ = smooth(SIM.arm_q(), start, 1.0)
    unled = arm.execute_samples(t, q, None, rate_hz=100.0).following_error_max.max()
    assert led < 0.02 < unled
