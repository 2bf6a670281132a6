from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import numpy as np
import pytest

from optgrasp.errors import BusError, BusTimeout, InvalidInput
from optgrasp.hardware.arm import ArmDriver, ServoConfigError
from optgrasp.hardware.bus import DynamixelBus
from optgrasp.hardware.servo_map import ServoMap
from optgrasp.hardware.servos import RAD_PER_TICK, rad_to_ticks
from optgrasp.hardware.sim import (
    Fault,
    ServoSpec,
    SimulatedChain,
    goals_outside_limits,
    specs_from_map,
)


class Smooth:
    """A cosine blend from q0 to q1 over ``duration`` seconds."""

    def __init__(self, q0, q1, duration: float) -> None:
        self.q0, self.q1, self.duration = np.asarray(q0, float), np.asarray(q1, float), duration

    def sample(self, dt: float):
        t = np.arange(0.0, self.duration + 1e-9, dt)
        s = 0.5 - 0.5 * np.cos(np.pi * t / self.duration)
        sd = 0.5 * np.pi / self.duration * np.sin(np.pi * t / self.duration)
        return t, self.q0 + np.outer(s, self.q1 - self.q0), np.outer(sd, self.q1 - self.q0)


# Justina's joint limits (rad), as the robot model gives them.
LOWER = np.array([-1.47, -0.21, -1.5707, -1.15, -1.5707, -1.35, -1.5707])
UPPER = np.array([1.47, 1.25, 1.5707, 2.15, 1.5707, 1.50, 1.5707])
NAMES = tuple(f"right_arm_j{i}" for i in range(1, 8))
TEST_LATENCY_S = 0.03
Q1 = np.array([-0.4, 0.5, 0.3, 1.0, -0.3, -0.5, 0.6])


def make_driver(chain: SimulatedChain, smap: ServoMap, **kw) -> tuple[ArmDriver, DynamixelBus]:
    bus = DynamixelBus(chain.port, latency_s=TEST_LATENCY_S)
    return ArmDriver(bus, smap, LOWER, UPPER, NAMES, **kw), bus


@pytest.fixture
def arm(chain, servo_map) -> Iterator[ArmDriver]:
    driver, bus = make_driver(chain, servo_map)
    driver.connect()
    bus.ping(1)  # the chain has applied everything connect() sent
    yield driver
    bus.close()


def flush(arm: ArmDriver) -> None:
    """A round trip: the chain has handled every packet sent before it."""
    arm.bus.ping(1)


def joint_goals_within_limits(chain: SimulatedChain, smap: ServoMap) -> bool:
    """Every goal ever written to a joint servo maps inside [LOWER, UPPER]."""
    return not goals_outside_limits(chain.goal_log, smap, LOWER, UPPER)


def arm_is_stopped(chain: SimulatedChain, smap: ServoMap, timeout: float = 3.0) -> bool:
    """All joint servos come to rest (torque off, or at their goal)."""
    def still() -> bool:
        with chain.lock:
            return all(chain.servo(j.id).velocity == 0.0 for j in smap.joints) and all(
                not chain.servo(j.id).get("torque_enable")
                or abs(chain.servo(j.id).position - chain.servo(j.id).get("goal_position")) < 0.5
                for j in smap.joints)
    end = time.monotonic() + timeout
    while time.monotonic() < end and not still():
        time.sleep(0.01)
    if not still():
        return False
    time.sleep(0.05)  # and nothing keeps streaming goals afterwards
    return still()


def chain_with(smap: ServoMap, **changes) -> SimulatedChain:
    specs = []
    for spec in specs_from_map(smap):
        change = changes.get(f"id{spec.id}", spec)
        if change is not None:
            specs.append(change)
    return SimulatedChain(specs)


# --- connect ---------------------------------------------------------------------------

def test_connect_configures_the_chain(chain, servo_map, arm) -> None:
    flush(arm)
    with chain.lock:
        for sid in servo_map.all_ids:
            assert chain.servo(sid).get("return_delay_time") == 0
        for sid in [j.id for j in servo_map.joints] + [servo_map.joints[0].slave.id]:
            assert chain.servo(sid).get("torque_enable") == 1
    state = arm.read_state()
    np.testing.assert_allclose(state.q, 0.0, atol=RAD_PER_TICK)
    assert set(state.slave_load) == {2}
    assert joint_goals_within_limits(chain, servo_map)


def test_no_servo_answering(servo_map) -> None:
    with chain_with(servo_map, id7=None) as sim:
        driver, bus = make_driver(sim, servo_map)
        with pytest.raises(BusTimeout, match=r"no servo answering at ID 7 \(right_arm_j6, MX-64\)"):
            driver.connect()
        bus.close()
        assert sim.goal_log == ()


def test_wrong_model_at_an_id(servo_map) -> None:
    with chain_with(servo_map, id4=ServoSpec(4, "MX-28")) as sim:
        driver, bus = make_driver(sim, servo_map)
        with pytest.raises(ServoConfigError, match=r"servo ID 4 \(right_arm_j3\) is a MX-28 "
                                                   r"\(model number 29\).* says MX-64"):
            driver.connect()
        bus.close()
        assert sim.goal_log == ()


@pytest.mark.parametrize(
    ("changes", "match"),
    [({"id2": ServoSpec(2, "MX-106", 2048, 0, 1)},
      r"slave ID 2 has drive mode 0x00, expected 0x03"),
     ({"id2": ServoSpec(2, "MX-106", 2048, 0x02, 1)},
      r"slave ID 2 has drive mode 0x02, expected 0x03"),
     ({"id1": ServoSpec(1, "MX-106", 2048, 0x02)}, r"master ID 1 is in slave drive mode")],
)
def test_drive_mode_of_the_pair(servo_map, changes, match: str) -> None:
    with chain_with(servo_map, **changes) as sim:
        driver, bus = make_driver(sim, servo_map)
        with pytest.raises(ServoConfigError, match=match):
            driver.connect()
        bus.close()


@pytest.mark.parametrize(
    ("sid", "cw", "ccw", "match"),
    [(3, 1900, 2600, r"right_arm_j2: EEPROM angle limits of servo ID 3 \(ticks 1900\.\.2600"),
     (8, 0, 3000, r"right_arm_j7: .* do not cover the joint limits \[-1\.5707, 1\.5707\]"),
     (5, 0, 0, r"right_arm_j4: servo ID 5 is in wheel mode"),
     (9, 2000, 4095, r"gripper right_gripper_left: closed_rad = -0\.2 rad is tick 1918")],
)
def test_angle_limits_must_cover_the_model(chain, servo_map, sid, cw, ccw, match: str) -> None:
    with chain.lock:
        chain.servo(sid).set("cw_angle_limit", cw)
        chain.servo(sid).set("ccw_angle_limit", ccw)
    driver, bus = make_driver(chain, servo_map)
    with pytest.raises(ServoConfigError, match=match):
        driver.connect()
    bus.close()
    assert chain.goal_log == ()


def test_joint_outside_its_limits_at_connect(chain, servo_map) -> None:
    with chain.lock:
        chain.servo(3).position = 2048 + round(-0.5 / RAD_PER_TICK)
    driver, bus = make_driver(chain, servo_map)
    with pytest.raises(ServoConfigError,
                       match=r"joint right_arm_j2 is at -0\.50.. rad, outside its limits"):
        driver.connect()
    bus.close()
    assert chain.goal_log == ()
    with chain.lock:
        assert not any(chain.servo(j.id).get("torque_enable") for j in servo_map.joints)


def test_limits_covering_exactly_are_accepted(chain, servo_map) -> None:
    with chain.lock:
        chain.servo(3).set("cw_angle_limit", 2048 + round(-0.21 / RAD_PER_TICK))
        chain.servo(3).set("ccw_angle_limit", 2048 + round(1.25 / RAD_PER_TICK))
    driver, bus = make_driver(chain, servo_map)
    driver.connect()
    bus.close()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"joint_names": ["a"] * 7}, "do not match the servo map"),
     ({"lower": LOWER[:6]}, "lower must be 7 finite values"),
     ({"upper": np.full(7, np.nan)}, "upper must be 7 finite values"),
     ({"lower": UPPER, "upper": LOWER}, "joint right_arm_j1: lower 1.47 must be below upper -1.47"),
     ({"on_error": "panic"}, "on_error must be one of")],
)
def test_constructor_bad_input(chain, servo_map, kwargs, match: str) -> None:
    args = {"lower": LOWER, "upper": UPPER, "joint_names": NAMES} | kwargs
    bus = DynamixelBus(chain.port, latency_s=TEST_LATENCY_S)
    on_error = args.pop("on_error", "hold")
    with pytest.raises(InvalidInput, match=match):
        ArmDriver(bus, servo_map, args["lower"], args["upper"], args["joint_names"],
                  on_error=on_error)
    bus.close()


def test_commands_before_connect_are_refused(chain, servo_map) -> None:
    driver, bus = make_driver(chain, servo_map)
    with pytest.raises(BusError, match="call connect"):
        driver.send(np.zeros(7))
    bus.close()
    assert chain.goal_log == ()


# --- send and read --------------------------------------------------------------------

def test_send_reaches_the_goal(chain, servo_map, arm) -> None:
    flush(arm)
    before = chain.instructions_seen
    arm.send(Q1)
    flush(arm)
    assert chain.instructions_seen == before + 2  # one sync-write packet, then the ping
    end = time.monotonic() + 3.0
    while time.monotonic() < end and np.max(np.abs(arm.read_state().q - Q1)) > RAD_PER_TICK:
        time.sleep(0.02)
    np.testing.assert_allclose(arm.read_state().q, Q1, atol=RAD_PER_TICK)
    with chain.lock:  # the slave follows its master, mirrored
        assert chain.servo(2).position == pytest.approx(4096 - chain.servo(1).position)


def test_joint_order_follows_the_names(chain, servo_map) -> None:
    names = NAMES[::-1]
    bus = DynamixelBus(chain.port, latency_s=TEST_LATENCY_S)
    driver = ArmDriver(bus, servo_map, LOWER[::-1], UPPER[::-1], names)
    driver.connect()
    driver.send(Q1[::-1])
    flush(driver)
    last = {g.servo_id: g.ticks for g in chain.goal_log}
    assert last[8] == 2048 + round(0.6 / RAD_PER_TICK)
    assert last[1] == 2048 + round(-0.4 / RAD_PER_TICK)
    bus.close()


@pytest.mark.parametrize(
    ("q", "match"),
    [(np.array([0, 1.3, 0, 0, 0, 0, 0.0]),
      r"joint right_arm_j2 = 1\.3 rad is outside its limits \[-0\.21, 1\.25\]"),
     (np.array([0, 0, 0, -1.2, 0, 0, 0.0]), r"joint right_arm_j4 = -1\.2 rad"),
     (np.zeros(6), r"q must have shape \(7,\)"),
     (np.array([0, 0, np.nan, 0, 0, 0, 0]), r"non-finite values at joint\(s\) \['right_arm_j3'\]")],
)
def test_send_refuses_bad_goals_and_sends_nothing(chain, servo_map, arm, q, match: str) -> None:
    before, seen = chain.goal_log, chain.instructions_seen
    with pytest.raises(InvalidInput, match=match):
        arm.send(q)
    assert chain.goal_log == before and chain.instructions_seen == seen


# --- streaming -------------------------------------------------------------------------

@pytest.mark.parametrize("rate", [100.0, 200.0])
def test_execute_streams_a_trajectory(chain, servo_map, arm, rate: float) -> None:
    report = arm.execute(Smooth(np.zeros(7), Q1, 0.5), rate_hz=rate)
    assert report.ok and report.error is None and report.stop_action is None
    assert report.n_sent == report.n_samples == int(0.5 * rate + 1e-6) + 1
    assert report.rate_hz == rate and report.achieved_rate_hz > 0
    assert report.following_error_max.shape == (7,)
    assert np.all(report.following_error_rms <= report.following_error_max)
    goals = [g for g in chain.goal_log if g.servo_id == 5]
    assert len(goals) == report.n_sent + 1  # plus the hold goal written at connect
    assert joint_goals_within_limits(chain, servo_map)


def test_numpy_scalars_are_accepted(chain, servo_map, arm) -> None:
    assert arm.execute(Smooth(np.zeros(7), Q1, 0.4), rate_hz=np.int64(100)).ok
    arm.close_gripper(torque_limit=np.float32(0.25))


def test_execute_samples_plain_arrays(chain, servo_map, arm) -> None:
    t, q, _ = Smooth(np.zeros(7), Q1, 0.5).sample(0.01)
    report = arm.execute_samples(t, q)  # 3.1 rad/s at most: within every servo's speed
    assert report.ok and report.n_sent == len(t) and report.rate_hz == pytest.approx(100.0)
    last = {g.servo_id: g.ticks for g in chain.goal_log}
    assert last[1] == 2048 + round(Q1[0] / RAD_PER_TICK)


def bad_samples():
    t, q, qd = Smooth(np.zeros(7), Q1, 0.1).sample(0.01)
    q_nan = q.copy()
    q_nan[3, 2] = np.nan
    t_flat = t.copy()
    t_flat[4] = t_flat[3]
    t_back = t.copy()
    t_back[5] = t_back[2]
    q_out = q.copy()
    q_out[6, 1] = 1.4
    return [
        ((t, q_nan, qd), r"q has non-finite values \(NaN/inf\) at sample\(s\) \[3\]"),
        ((t_flat, q, qd), r"time step t\[4\] - t\[3\] = 0 s must be > 0"),
        ((t_back, q, qd), r"time step t\[5\] - t\[4\] = -0\.02 s must be > 0"),
        ((t, q_out, qd), r"sample 6: joint right_arm_j2 = 1\.4 rad is outside its limits"),
        ((t, q[:, :6], qd), r"q must have shape \(11, 7\)"),
        ((t[:, None], q, qd), r"t must have shape \(N,\)"),
        ((t, q, qd[:, :3]), r"qd must have shape"),
        ((t, q + np.array([0.5, 0, 0, 0, 0, 0, 0]), qd),
         r"trajectory starts 0\.5000 rad away .* right_arm_j1"),
    ]


@pytest.mark.parametrize(("args", "match"), bad_samples())
def test_bad_trajectories_send_nothing(chain, servo_map, arm, args, match: str) -> None:
    before = chain.goal_log
    with pytest.raises(InvalidInput, match=match):
        arm.execute_samples(*args)
    assert chain.goal_log == before


def test_velocity_limit_refuses_fast_trajectories(chain, servo_map) -> None:
    bus = DynamixelBus(chain.port, latency_s=TEST_LATENCY_S)
    vmax = np.full(7, 2.0)
    driver = ArmDriver(bus, servo_map, LOWER, UPPER, NAMES, velocity_limit=vmax)
    driver.connect()
    flush(driver)
    before = chain.goal_log
    # peak speed of the blend: pi / 2 * 1.0 rad / 0.3 s = 5.2 rad/s on joint 4
    with pytest.raises(InvalidInput,
                       match=r"joint right_arm_j4 moves at .* above its velocity limit 2 rad/s"):
        driver.execute(Smooth(np.zeros(7), Q1, 0.3))
    t, q, qd = Smooth(np.zeros(7), Q1, 0.3).sample(0.01)
    with pytest.raises(InvalidInput, match=r"\(in qd\)"):
        driver.execute_samples(t[:1], q[:1], qd[:1] + 3.0)
    flush(driver)
    assert chain.goal_log == before
    assert driver.execute(Smooth(np.zeros(7), Q1, 1.0)).ok  # 1.6 rad/s peak
    with pytest.raises(InvalidInput, match="velocity_limit must be 7 positive values"):
        ArmDriver(bus, servo_map, LOWER, UPPER, NAMES, velocity_limit=np.zeros(7))
    bus.close()


@pytest.mark.parametrize("rate", [0.0, -100.0, float("nan"), float("inf")])
def test_bad_rate_sends_nothing(chain, servo_map, arm, rate: float) -> None:
    before = chain.goal_log
    with pytest.raises(InvalidInput, match="rate_hz must be a finite positive number"):
        arm.execute(Smooth(np.zeros(7), Q1, 0.1), rate_hz=rate)
    with pytest.raises(InvalidInput, match="on_error must be one of"):
        arm.execute(Smooth(np.zeros(7), Q1, 0.1), on_error="ignore")
    assert chain.goal_log == before


def inject_later(chain: SimulatedChain, delay: float, *args) -> threading.Timer:
    timer = threading.Timer(delay, chain.inject, args)
    timer.start()
    return timer


@pytest.mark.parametrize(
    ("fault", "count", "status"),
    [(Fault.DROP, 1000, "bus_error"), (Fault.BAD_CHECKSUM, 1000, "bus_error"),
     (Fault.LATE, 1000, "bus_error"), (Fault.OVERLOAD, 1, "servo_error"),
     (Fault.OVERHEATING, 1, "servo_error")],
)
@pytest.mark.parametrize("on_error", ["hold", "torque_off"])
def test_faults_during_execution_stop_the_arm(chain, servo_map, arm, fault, count, status,
                                              on_error) -> None:
    timer = inject_later(chain, 0.1, 5, fault, count)
    report = arm.execute(Smooth(np.zeros(7), Q1, 0.6), rate_hz=100, on_error=on_error)
    timer.join()
    flush(arm)
    assert report.status == status and "servo ID 5" in report.error
    assert 0 < report.n_sent < report.n_samples
    assert report.stop_action == on_error
    assert arm_is_stopped(chain, servo_map)
    assert joint_goals_within_limits(chain, servo_map)
    if on_error == "torque_off":
        with chain.lock:
            assert not any(chain.servo(j.id).get("torque_enable") for j in servo_map.joints)


def test_chain_lost_during_execution(servo_map) -> None:
    sim = SimulatedChain(servo_map).start()
    driver, bus = make_driver(sim, servo_map)
    driver.connect()
    timer = threading.Timer(0.1, sim.close)
    timer.start()
    report = driver.execute(Smooth(np.zeros(7), Q1, 0.5))
    timer.join()
    assert report.status == "bus_error" and "failed" in report.error
    assert report.stop_action == "failed"
    with pytest.raises(BusError, match="serial port"):
        driver.stop()
    with pytest.raises(BusError, match="could not stop the arm"):
        driver.stop(torque_off=False)
    bus.close()


def test_transient_fault_during_execution_is_retried(chain, servo_map, arm) -> None:
    timer = inject_later(chain, 0.05, 4, Fault.DROP, 1)
    report = arm.execute(Smooth(np.zeros(7), Q1, 0.5), rate_hz=100)
    timer.join()
    assert report.ok and report.n_sent == report.n_samples
    assert arm.bus.stats().retries >= 1


def test_fault_before_the_first_sample_is_reported(chain, servo_map, arm) -> None:
    flush(arm)
    chain.inject(6, Fault.OVERLOAD)
    before = len(chain.goal_log)
    report = arm.execute(Smooth(np.zeros(7), Q1, 0.2))
    flush(arm)
    assert report.status == "servo_error" and report.n_sent == 0
    assert "overload" in report.error
    assert joint_goals_within_limits(chain, servo_map) and len(chain.goal_log) - before <= 7


# --- stop and gripper -------------------------------------------------------------------

def test_emergency_stop_turns_every_torque_off(chain, servo_map, arm) -> None:
    arm.send(Q1)
    arm.stop()
    flush(arm)
    with chain.lock:
        assert not any(chain.servo(sid).get("torque_enable") for sid in servo_map.all_ids)
    assert arm_is_stopped(chain, servo_map)


def test_stop_and_hold(chain, servo_map, arm) -> None:
    arm.send(Q1)
    time.sleep(0.05)
    arm.stop(torque_off=False)
    flush(arm)
    assert arm_is_stopped(chain, servo_map)
    held = rad_to_ticks(arm.last_state.q, 1, 2048)
    last = {g.servo_id: g.ticks for g in chain.goal_log}
    assert [last[j.id] for j in servo_map.joints] == held.tolist()
    with chain.lock:
        assert chain.servo(1).get("torque_enable") == 1


def test_gripper_open_close_with_torque_limit(chain, servo_map, arm) -> None:
    g = servo_map.gripper
    arm.close_gripper()
    flush(arm)
    with chain.lock:
        left, right = chain.servo(9), chain.servo(10)
        assert left.get("torque_limit") == right.get("torque_limit") == round(0.3 * 1023)
        assert left.get("goal_position") == 2048 + round(g.closed_rad / RAD_PER_TICK)
        assert right.get("goal_position") == 2048 - round(g.closed_rad / RAD_PER_TICK)
    arm.open_gripper(torque_limit=0.5)
    flush(arm)
    with chain.lock:
        assert chain.servo(9).get("torque_limit") == round(0.5 * 1023)
        assert chain.servo(9).get("goal_position") == 2048 + round(g.open_rad / RAD_PER_TICK)
    with pytest.raises(InvalidInput,
                       match="torque limit must be a fraction in \\[0, 1\\], got 1.5"):
        arm.close_gripper(torque_limit=1.5)


def test_no_gripper_in_the_map(chain, servo_map) -> None:
    from dataclasses import replace
    smap = replace(servo_map, gripper=None)
    driver, bus = make_driver(chain, smap)
    driver.connect()
    with pytest.raises(InvalidInput, match="has no gripper"):
        driver.close_gripper()
    bus.close()


def test_wait_lets_time_pass_and_checks_its_input(chain, servo_map) -> None:
    driver, bus = make_driver(chain, servo_map)
    t0 = time.monotonic()
    driver.wait(0.05)
    driver.wait(0)
    assert time.monotonic() - t0 >= 0.05
    for bad in (-0.1, float("nan"), float("inf"), "1", True, None):
        with pytest.raises(InvalidInput, match=r"wait needs a finite duration >= 0 \(s\), got "):
            driver.wait(bad)
    with pytest.raises(InvalidInput, match=r"got -0.1$"):
        driver.wait(-0.1)
    bus.close()
