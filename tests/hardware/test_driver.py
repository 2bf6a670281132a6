import numpy as np
import pytest

from optgrasp.errors import InvalidInput
from optgrasp.hardware.arm import ArmDriver
from optgrasp.hardware.driver import Driver, RecordingDriver
from optgrasp.hardware.samples import ExecutionStatus, StopAction


def _driver(robot, q0=None):
    return RecordingDriver(robot.lower, robot.upper, q0)


DRIVER_METHODS = ("read_state", "execute_samples", "open_gripper", "close_gripper",
                  "read_gripper", "wait", "stop")


def test_the_servo_chain_and_the_recording_arm_are_drivers(robot):
    assert isinstance(_driver(robot), Driver)
    missing = [m for m in DRIVER_METHODS if not callable(getattr(ArmDriver, m, None))]
    assert not missing, f"ArmDriver lacks {missing}"


def test_the_mujoco_arm_is_a_driver():
    pytest.importorskip("mujoco")
    from optgrasp.sim.driver import SimArm

    for cls in (SimArm,):
        missing = [m for m in DRIVER_METHODS if not callable(getattr(cls, m, None))]
        assert not missing, f"{cls.__name__} lacks {missing}"


def test_the_recording_driver_follows_the_samples_and_keeps_every_command(robot):
    d = _driver(robot, np.zeros(7))
    t = np.linspace(0.0, 1.0, 11)
    q = np.outer(t, np.full(7, 0.2))
    rep = d.execute_samples(t, q, rate_hz=10.0)
    assert rep.status is ExecutionStatus.COMPLETED and rep.n_sent == 11
    assert np.allclose(d.read_state().q, q[-1])
    before = d.close_gripper()  # the fingers take the goal, and reach it while the arm waits
    d.wait(0.5)
    after = d.read_gripper()
    closed = d.servo_map.gripper.closed_rad
    assert all(a == pytest.approx(closed) for a in after.angle.values())
    assert all(a != pytest.approx(closed) for a in before.angle.values())
    assert before.goal_ticks == after.goal_ticks
    assert d.stop(torque_off=False).action is StopAction.HOLD
    assert d.kinds() == ["execute", "close_gripper", "wait", "stop"]


def test_the_recording_driver_refuses_what_a_real_arm_would(robot):
    d = _driver(robot, np.zeros(7))
    t = np.array([0.0, 0.1])
    with pytest.raises(InvalidInput, match="first sample is 0.500 rad from the measured"):
        d.execute_samples(t, np.full((2, 7), 0.5))
    bad = np.zeros((2, 7))
    bad[1, 0] = robot.upper[0] + 0.1
    with pytest.raises(InvalidInput, match="outside its limits"):
        d.execute_samples(t, bad)
    with pytest.raises(InvalidInput, match="wait needs a finite duration"):
        d.wait(-1.0)
    with pytest.raises(InvalidInput, match="one value per joint of the servo map"):
        RecordingDriver(robot.lower[:6], robot.upper[:6])
    assert d.commands == []


@pytest.mark.parametrize("bad", [-0.1, float("nan"), float("inf"), True, "1"])
def test_every_driver_refuses_the_same_bad_durations(bad):
    from optgrasp.hardware.samples import check_duration

    with pytest.raises(InvalidInput, match=r"wait needs a finite duration >= 0 \(s\), got "):
        check_duration(bad)
    assert check_duration(0) == 0.0 and check_duration(0.25) == 0.25
