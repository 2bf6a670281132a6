"""Fault reports of the arm driver that are true: per-servo status, confirmed stops,
tracking errors, the gripper read back."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from optgrasp.errors import BusError, InvalidInput
from optgrasp.hardware.arm import ArmDriver, GripperError
from optgrasp.hardware.bus import DynamixelBus
from optgrasp.hardware.samples import ServoHealth
from optgrasp.hardware.sim import Fault

from .test_arm import LOWER, NAMES, Q1, TEST_LATENCY_S, UPPER, Smooth, joint_goals_within_limits


@pytest.fixture
def arm(chain, servo_map):
    bus = DynamixelBus(chain.port, latency_s=TEST_LATENCY_S)
    driver = ArmDriver(bus, servo_map, LOWER, UPPER, NAMES)
    driver.connect()
    bus.ping(1)
    yield driver
    bus.close()


def _inject_all_later(chain, delay: float, fault: Fault, count: int = 1) -> threading.Timer:
    def go() -> None:
        for s in chain.servos:
            chain.inject(s.id, fault, count)

    timer = threading.Timer(delay, go)
    timer.start()
    return timer


def test_a_completed_run_reports_every_servo(arm) -> None:
    rep = arm.execute(Smooth(np.zeros(7), Q1, 0.5), rate_hz=100)
    assert rep.ok, rep.error
    assert [s.id for s in rep.servos] == [1, 3, 4, 5, 6, 7, 8, 2]
    assert all(s.health is ServoHealth.OK for s in rep.servos)
    assert rep.servos[-1].role == "right_arm_j1 slave"


def test_a_frozen_chain_is_not_reported_as_held(chain, servo_map, arm) -> None:
    timer = _inject_all_later(chain, 0.1, Fault.FREEZE, 1_000_000)
    rep = arm.execute(Smooth(np.zeros(7), Q1, 0.6), rate_hz=100, on_error="hold")
    timer.join()
    assert rep.status == "bus_error"
    assert rep.stop_action == "failed"
    assert set(rep.stop_unconfirmed) == {1, 2, 3, 4, 5, 6, 7, 8}
    assert all(s.health is ServoHealth.NO_REPLY for s in rep.servos)
    with pytest.raises(BusError, match=r"could not stop the arm: no servo on .* confirmed"):
        arm.stop()
    with pytest.raises(BusError, match="could not stop the arm"):
        arm.stop(torque_off=False)
    chain.clear_faults()
    assert joint_goals_within_limits(chain, servo_map)


def test_a_stop_names_the_servo_that_did_not_confirm(chain, arm) -> None:
    chain.inject(6, Fault.FREEZE, 1_000_000)
    rep = arm.stop()
    assert rep.action == "torque_off" and rep.unconfirmed == (6,)
    assert 6 not in rep.confirmed and 9 in rep.confirmed


@pytest.mark.parametrize("fault", [Fault.STALL, Fault.IGNORE_GOALS])
def test_a_servo_left_behind_ends_the_run_as_a_tracking_error(chain, servo_map, arm,
                                                               fault) -> None:
    timer = threading.Timer(0.1, chain.inject, (5, fault, 1_000_000))
    timer.start()
    rep = arm.execute(Smooth(np.zeros(7), Q1, 0.8), rate_hz=100)
    timer.join()
    assert rep.status == "tracking_error" and not rep.ok
    assert "right_arm_j4 (servo ID 5)" in rep.error and "behind" in rep.error
    assert rep.n_sent < rep.n_samples and rep.stop_action == "hold"
    health = {s.id: s.health for s in rep.servos}
    assert health[5] is ServoHealth.BEHIND
    assert all(h is ServoHealth.OK for sid, h in health.items() if sid != 5)
    assert joint_goals_within_limits(chain, servo_map)


def test_both_gripper_servos_in_overload_fail_the_close(chain, arm) -> None:
    chain.inject(9, Fault.OVERLOAD)
    chain.inject(10, Fault.OVERLOAD)
    with pytest.raises(GripperError, match=r"ID 9 \(gripper\) error, ID 10 \(gripper\) error"):
        arm.close_gripper()


def test_a_silent_gripper_fails_the_close(chain, arm) -> None:
    chain.inject(10, Fault.FREEZE, 1_000_000)
    with pytest.raises(GripperError, match=r"ID 10 \(gripper\) no_reply") as info:
        arm.open_gripper()
    assert info.value.state.servos[0].health is ServoHealth.OK


def test_a_gripper_that_ignores_its_goal_fails(chain, arm) -> None:
    chain.inject(9, Fault.IGNORE_GOALS, 1)
    with pytest.raises(GripperError,
                       match=r"gripper: servo ID\(s\) \[9\] answered but did not take the goal"):
        arm.close_gripper()


def test_the_gripper_is_read_back(chain, servo_map, arm) -> None:
    g = servo_map.gripper
    state = arm.close_gripper()
    assert state.ok and set(state.angle) == {9, 10} and all(state.torque_on.values())
    arm.wait(0.4)
    after = arm.read_gripper()
    assert all(abs(a - g.closed_rad) < 0.01 for a in after.angle.values())


@pytest.mark.parametrize("q", [np.zeros(7) + 0.1j, np.array(["0"] * 7)])
def test_send_refuses_complex_and_text(chain, arm, q) -> None:
    before = chain.goal_log
    with pytest.raises(InvalidInput, match=r"q must be real numbers \(rad\), got dtype"):
        arm.send(q)
    with pytest.raises(InvalidInput, match=r"q must be real numbers"):
        arm.execute_samples([0.0, 0.01], np.vstack([q, q]))
    assert chain.goal_log == before


def test_max_following_error_is_checked(chain, servo_map) -> None:
    bus = DynamixelBus(chain.port, latency_s=TEST_LATENCY_S)
    for bad in (0.0, -1.0, float("nan"), float("inf"), True, "0.1"):
        with pytest.raises(InvalidInput, match=r"max_following_error must be a positive finite"):
            ArmDriver(bus, servo_map, LOWER, UPPER, NAMES, max_following_error=bad)
    bus.close()
