"""The arm driver streams the motion planner's trajectories to the simulated chain."""

from __future__ import annotations

import time

import numpy as np

import optgrasp.motion as motion
import optgrasp.robot as og
from optgrasp.hardware.arm import ArmDriver
from optgrasp.hardware.bus import DynamixelBus
from optgrasp.hardware.servos import RAD_PER_TICK, ticks_to_rad


def test_execute_a_planned_joint_move(chain, servo_map) -> None:
    robot = og.load_robot()
    goal = np.array([-0.4, 0.5, 0.3, 1.0, -0.3, -0.5, 0.6])
    traj = motion.plan_motion(robot, np.zeros(robot.nq), [goal])
    assert traj.success
    with DynamixelBus(chain.port, latency_s=0.03) as bus:
        arm = ArmDriver(bus, servo_map, robot.lower, robot.upper, robot.joint_names,
                        velocity_limit=robot.velocity_limit)
        arm.connect()
        report = arm.execute(traj, rate_hz=100)
        assert report.ok and report.n_sent == report.n_samples
        end = time.monotonic() + 2.0  # the servos finish the last few ticks
        while time.monotonic() < end and np.abs(arm.read_state().q - goal).max() > RAD_PER_TICK:
            time.sleep(0.01)
        np.testing.assert_allclose(arm.read_state().q, goal, atol=RAD_PER_TICK)
    index = {j.id: (i, j) for i, j in enumerate(servo_map.joints)}
    for g in chain.goal_log:
        if g.servo_id in index:
            i, j = index[g.servo_id]
            q = float(ticks_to_rad(g.ticks, j.direction, j.zero_ticks))
            assert robot.lower[i] - RAD_PER_TICK <= q <= robot.upper[i] + RAD_PER_TICK
