import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

mujoco = pytest.importorskip("mujoco")

from optgrasp.errors import InvalidInput  # noqa: E402
from optgrasp.perception.synthetic import CATALOGUE  # noqa: E402
from optgrasp.robot import load_robot  # noqa: E402
from optgrasp.sim.scene import (  # noqa: E402
    PHYSICAL,
    build_scene,
    finger_angle,
    finger_width,
    place_object,
    reset,
)

ROBOT = load_robot()
SIM = build_scene(ROBOT, "juice box")


def test_every_catalogue_object_has_physical_properties_and_compiles():
    assert set(PHYSICAL) == set(CATALOGUE)
    for name in CATALOGUE:
        sim = build_scene(ROBOT, name)
        assert sim.model.body_mass[sim.object_body] == pytest.approx(PHYSICAL[name].mass)


def test_joint_limits_equal_the_urdf():
    ids = [mujoco.mj_name2id(SIM.model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in ROBOT.joint_names]
    np.testing.assert_array_equal(SIM.model.jnt_range[ids, 0], ROBOT.lower)
    np.testing.assert_array_equal(SIM.model.jnt_range[ids, 1], ROBOT.upper)


def test_actuator_force_limited_by_the_servo_stall_torque():
    rng = SIM.model.actuator_forcerange[SIM.arm_act]
    np.testing.assert_allclose(rng[:, 1], ROBOT.effort_limit)
    np.testing.assert_allclose(rng[:, 0], -ROBOT.effort_limit)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=7, max_size=7))
def test_tool_site_matches_robot_fk(u):
    q = ROBOT.lower + np.asarray(u) * (ROBOT.upper - ROBOT.lower)
    SIM.data.qpos[SIM.arm_qpos] = q
    mujoco.mj_kinematics(SIM.model, SIM.data)
    np.testing.assert_allclose(SIM.tool_pose(), ROBOT.fk(q), atol=1e-6)


@settings(max_examples=15, deadline=None)
@given(st.floats(0.3, 0.6), st.floats(-0.4, 0.0), st.floats(-math.pi, math.pi))
def test_place_object_stands_it_on_the_table(x, y, yaw):
    place_object(SIM, x, y, yaw)
    T = SIM.object_pose()
    np.testing.assert_allclose(T[:3, 3], [x, y, 0.75 + CATALOGUE["juice box"].size[2] / 2])
    assert math.atan2(T[1, 0], T[0, 0]) == pytest.approx(yaw, abs=1e-9) or \
        abs(abs(yaw) - math.pi) < 1e-9


def test_arm_holds_a_posture_against_gravity():
    q = np.array([-0.9, 0.2, 0.3, 2.0, 0.0, 0.5, 0.0])
    place_object(SIM, 0.45, -0.2, 0.0)
    reset(SIM, q)
    for _ in range(500):
        mujoco.mj_step(SIM.model, SIM.data)
    assert np.abs(SIM.arm_q() - q).max() < 0.01
    assert SIM.object_pose()[2, 3] == pytest.approx(0.75 + 0.135 / 2, abs=2e-3)


def test_friction_holds_an_object_pushed_below_its_slide_limit():
    # half the sideways force that would slide the object: dry friction holds it still,
    # MuJoCo's soft friction at impratio 1 lets it creep 1.3 mm in this second
    m = SIM.model
    geom = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n) for n in ("table", "object_geom")]
    mu = float(m.geom_friction[geom, 0].max())  # MuJoCo takes the larger of the pair
    weight = float(m.body_subtreemass[SIM.object_body]) * 9.81
    place_object(SIM, 0.40, -0.20, 0.3)
    reset(SIM, np.zeros(7))
    for _ in range(50):
        mujoco.mj_step(m, SIM.data)
    start = SIM.object_pose()[:2, 3].copy()
    SIM.data.xfrc_applied[SIM.object_body, 0] = 0.5 * mu * weight
    try:
        for _ in range(int(round(1.0 / m.opt.timestep))):
            mujoco.mj_step(m, SIM.data)
    finally:
        SIM.data.xfrc_applied[SIM.object_body] = 0.0
    assert np.linalg.norm(SIM.object_pose()[:2, 3] - start) < 0.6e-3


def test_finger_angle_is_zero_width_at_the_pivots_and_opens_outward():
    assert finger_angle(0.078) == pytest.approx(0.0)  # inner faces: pivots 90 mm - 12 mm
    assert finger_angle(0.10) < 0 < finger_angle(0.05)
    assert finger_angle(0.10) == pytest.approx(ROBOT.full_model.lowerPositionLimit[
        ROBOT.full_model.joints[ROBOT.full_model.getJointId("right_finger_a_joint")].idx_q])


def test_bad_inputs_name_the_value():
    with pytest.raises(InvalidInput, match="unknown catalogue object 'teapot'"):
        build_scene(ROBOT, "teapot")
    with pytest.raises(InvalidInput, match="timestep must be in"):
        build_scene(ROBOT, "book", timestep=0.0)
    with pytest.raises(InvalidInput, match=r"off the table"):
        place_object(SIM, 2.0, 0.0, 0.0)
    with pytest.raises(InvalidInput, match="object yaw must be finite, got nan"):
        place_object(SIM, 0.4, 0.0, float("nan"))
    with pytest.raises(InvalidInput, match="gripper width 0.5 m"):
        finger_angle(0.5)


@settings(max_examples=50, deadline=None)
@given(st.floats(0.0, 0.10), st.floats(0.0, 0.10))
def test_the_measured_gap_is_the_inverse_of_the_finger_angle(w1, w2):
    # each finger holds its half of its gap; the fingers' gap is the sum of the halves
    gap = finger_width((finger_angle(w1), finger_angle(w2)))
    assert gap == pytest.approx(0.5 * (w1 + w2), abs=1e-9)
