from __future__ import annotations

import math

import numpy as np
import pytest

from optgrasp.errors import InvalidInput
from optgrasp.motion.settings import (
    MX_ACCELERATION_MAX_UNITS,
    MX_ACCELERATION_UNIT,
    MotionLimits,
    MotionSettings,
)


def test_default_acceleration_is_a_small_fraction_of_the_mx_register_range():
    register_max = MX_ACCELERATION_UNIT * MX_ACCELERATION_MAX_UNITS
    assert register_max == pytest.approx(38.05, abs=0.01)
    assert MotionLimits().acceleration < 0.25 * register_max


def test_resolve_scales_the_servo_speeds(robot):
    v, a, j = MotionLimits(velocity_scale=0.5).resolve(robot.velocity_limit)
    np.testing.assert_allclose(v, 0.5 * robot.velocity_limit)
    # MX-106 on joint 1: 45 rpm no-load
    assert v[0] == pytest.approx(0.5 * 45 * 2 * math.pi / 60)
    np.testing.assert_allclose(a, 3.0)
    np.testing.assert_allclose(j, 15.0)


def test_near_scale_slows_velocity_acceleration_and_jerk(robot):
    lim = MotionLimits(near_scale=0.25, acceleration=[1, 2, 3, 4, 5, 6, 7])
    far, near = lim.resolve(robot.velocity_limit), lim.resolve(robot.velocity_limit, near=True)
    for f, n in zip(far, near, strict=True):
        np.testing.assert_allclose(n, 0.25 * f)
    np.testing.assert_allclose(far[1], np.arange(1, 8))


def test_limits_are_hashable_and_comparable():
    assert MotionLimits(acceleration=[1.0, 2.0]) == MotionLimits(acceleration=(1.0, 2.0))
    assert hash(MotionSettings()) == hash(MotionSettings())


@pytest.mark.parametrize("kwargs, match", [
    (dict(velocity_scale=0.0), "velocity_scale must be a number in \\(0, 1\\], got 0.0"),
    (dict(velocity_scale=1.5), "velocity_scale .* got 1.5"),
    (dict(near_scale=float("nan")), "near_scale .* got nan"),
    (dict(acceleration=-1.0), "acceleration must be finite and > 0 .* got -1.0"),
    (dict(jerk=[1.0, float("inf")]), "jerk must be finite and > 0 .* got \\[1.0, inf\\]"),
    (dict(jerk="fast"), "jerk must be a positive number .* got 'fast'"),
    (dict(acceleration=[]), "acceleration must be finite and > 0"),
])
def test_bad_limits(kwargs, match):
    with pytest.raises(InvalidInput, match=match):
        MotionLimits(**kwargs)


def test_per_joint_limits_must_match_the_joint_count(robot):
    with pytest.raises(InvalidInput, match="jerk has 2 entries but the robot has 7 joints"):
        MotionLimits(jerk=[1.0, 2.0]).resolve(robot.velocity_limit)


@pytest.mark.parametrize("kwargs, match", [
    (dict(check_step=0.0), "check_step must be a finite angle > 0 \\(rad\\), got 0.0"),
    (dict(table_margin=-0.01), "table_margin must be a finite number >= 0, got -0.01"),
    (dict(gripper_time=float("nan")), "gripper_time must be a finite number >= 0, got nan"),
    (dict(carry_pad=-0.02), "carry_pad must be a finite number >= 0, got -0.02"),
    (dict(close_width=0.2), "close_width 0.2 m is wider than open_width 0.1 m"),
    (dict(limits=3), "limits must be a MotionLimits, got int"),
])
def test_bad_settings(kwargs, match):
    with pytest.raises(InvalidInput, match=match):
        MotionSettings(**kwargs)
