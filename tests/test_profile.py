from types import SimpleNamespace

import numpy as np

from optgrasp.hardware.servo_map import default_servo_map_path, load_servo_map
from optgrasp.profile import GENERIC, JUSTINA, JUSTINA_READY, profile_of
from optgrasp.robot import load_robot


def test_both_of_justinas_arms_have_the_justina_profile(robot, left_robot):
    assert profile_of(robot) is JUSTINA and profile_of(left_robot) is JUSTINA
    assert JUSTINA.closed_form_ik and JUSTINA.default_ik == "auto"


def test_a_shortened_chain_or_a_duck_typed_robot_is_generic():
    forearm = load_robot(tip="right_arm_link5")  # Justina's URDF, but not the 7-DOF arm
    assert profile_of(forearm) is GENERIC
    assert profile_of(SimpleNamespace(arm="right", nq=7)) is GENERIC  # no DH model
    assert GENERIC.ready is None and GENERIC.default_ik == "nlp"


def test_the_ready_posture_is_within_the_joint_limits(robot):
    q = np.array(JUSTINA_READY)
    assert q.shape == (robot.nq,)
    assert np.all(q >= robot.lower) and np.all(q <= robot.upper)


def test_the_profiles_servo_map_is_the_default_and_loads():
    path = default_servo_map_path()
    assert path.name == JUSTINA.servo_map
    assert len(load_servo_map(path).joints) == 7
