"""ArmDriver.open_gripper(width=): the released width reaches the finger servos' goals."""

from __future__ import annotations

import numpy as np
import pytest

from optgrasp.errors import InvalidInput
from optgrasp.hardware.arm import ArmDriver
from optgrasp.hardware.bus import DynamixelBus
from optgrasp.hardware.servo_map import GRIPPER_MAX_WIDTH
from optgrasp.hardware.servos import rad_to_ticks

LOWER = np.array([-1.47, -0.21, -1.5707, -1.15, -1.5707, -1.35, -1.5707])
UPPER = np.array([1.47, 1.25, 1.5707, 2.15, 1.5707, 1.50, 1.5707])
NAMES = tuple(f"right_arm_j{i}" for i in range(1, 8))


@pytest.fixture
def arm(chain, servo_map):
    bus = DynamixelBus(chain.port, latency_s=0.03)
    driver = ArmDriver(bus, servo_map, LOWER, UPPER, NAMES)
    driver.connect()
    yield driver
    bus.close()


def test_an_open_width_sets_the_finger_goals_between_closed_and_open(chain, servo_map, arm):
    g = servo_map.gripper
    width = 0.06
    state = arm.open_gripper(width=width)
    angle = g.closed_rad + width / GRIPPER_MAX_WIDTH * (g.open_rad - g.closed_rad)
    arm.bus.ping(1)
    with chain.lock:
        for f in g.servos:
            goal = int(rad_to_ticks(angle, f.direction, f.zero_ticks))
            assert chain.servo(f.id).get("goal_position") == goal
            assert state.goal_ticks[f.id] == goal
    # no width: the map's open angle, as before
    arm.open_gripper()
    arm.bus.ping(1)
    with chain.lock:
        f = g.servos[0]
        assert chain.servo(f.id).get("goal_position") == int(
            rad_to_ticks(g.open_rad, f.direction, f.zero_ticks))


@pytest.mark.parametrize("width", [-0.01, 0.2, float("nan"), True])
def test_a_bad_width_is_refused(arm, width):
    with pytest.raises(InvalidInput, match=r"gripper width must be in \[0, 0.1\] m"):
        arm.open_gripper(width=width)
