import math
import runpy
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from optgrasp.errors import InvalidInput, ModelError, UnknownFrame
from optgrasp.robot import justina_urdf, load_robot

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("fixture", ["robot", "left_robot"])
def test_urdf_and_dh_agree_on_10000_random_configurations(fixture, request):
    robot = request.getfixturevalue(fixture)
    rng = np.random.default_rng(0)
    Q = robot.random_q(10_000, rng)
    base_inv = np.linalg.inv(robot.dh_base_pose)
    urdf = np.array([base_inv @ robot.fk(q) for q in Q])
    err = np.abs(urdf - robot.dh_fk(Q)).max()
    print(f"max |T_urdf - T_dh| over 10,000 configurations ({robot.arm} arm): {err:.2e}")
    assert err < 1e-9


def test_left_arm_mirrors_the_right_one(robot, left_robot):
    q = np.array([0.3, 0.5, -0.2, 1.0, 0.4, -0.6, 0.9])
    R, L = robot.fk(q), left_robot.fk(q)
    M = np.diag([1.0, -1.0, 1.0, 1.0])
    np.testing.assert_allclose(L, M @ R @ M, atol=1e-12)
    assert L[1, 3] == pytest.approx(-R[1, 3])


def test_vectorised_chain_matches_pinocchio(robot):
    Q = robot.random_q(200, np.random.default_rng(3))
    batch = robot.fk_batch(Q)
    for q, T in zip(Q, batch, strict=True):
        np.testing.assert_allclose(T, robot.fk(q), atol=1e-12)


def test_unchecked_fk_is_fk(robot):
    rng = np.random.default_rng(5)
    for q in robot.random_q(20, rng):
        np.testing.assert_array_equal(robot.fk_unchecked(q), robot.fk(q))


def test_mounting_arm_hangs_down_at_zero(robot):
    T = robot.fk(np.zeros(7))
    # shoulder at torso (0.80) + 0.40, arm 0.731 m long hanging down
    np.testing.assert_allclose(T[:3, 3], [0.0, -0.225, 1.20 - 0.731], atol=1e-12)
    np.testing.assert_allclose(T[:3, 2], [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(robot.dh_base_pose[:3, 3], [0, -0.225, 1.20], atol=1e-12)


def test_limits_velocities_and_efforts_come_from_the_thesis_and_servos(robot):
    np.testing.assert_allclose(robot.lower, [-1.47, -0.21, -1.5707, -1.15, -1.5707, -1.35, -1.5707])
    np.testing.assert_allclose(robot.upper, [1.47, 1.25, 1.5707, 2.15, 1.5707, 1.50, 1.5707])
    rpm = 2 * math.pi / 60
    np.testing.assert_allclose(robot.velocity_limit,
                               np.array([45, 45, 63, 45, 45, 63, 55]) * rpm)
    np.testing.assert_allclose(robot.effort_limit, [16.8, 8.4, 6.0, 8.4, 8.4, 6.0, 2.5])
    assert robot.joint_names == tuple(f"right_arm_j{i}" for i in range(1, 8))
    with pytest.raises(ValueError):
        robot.lower[0] = 0.0  # read-only


def test_arm_mass_is_18_kg():
    model = pin.buildModelFromUrdf(str(justina_urdf()))
    arm = [model.inertias[j].mass for j in range(1, model.njoints)
           if model.names[j].startswith("right_")]
    assert sum(arm) == pytest.approx(1.8)
    for j in range(1, model.njoints):
        assert model.inertias[j].mass > 0


def test_jacobian_matches_finite_differences(robot):
    q = np.array([0.2, 0.4, -0.3, 1.1, 0.5, -0.4, 0.3])
    J = robot.jacobian(q)
    h = 1e-6
    T0 = robot.fk(q)
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = h
        T1 = robot.fk(q + dq)
        np.testing.assert_allclose((T1[:3, 3] - T0[:3, 3]) / h, J[:3, i], atol=1e-5)
        dR = T1[:3, :3] @ T0[:3, :3].T
        w = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]]) / (2 * h)
        np.testing.assert_allclose(w, J[3:, i], atol=1e-5)


def test_tool_frame_approach_and_closing_axes(robot):
    q = np.array([0.1, 0.3, 0.2, 0.9, -0.3, 0.5, 0.7])
    T = robot.fk(q)
    wrist = T[:3, 3] - 0.165 * T[:3, 2]
    fa = robot.frame_pose("right_finger_a", q)[:3, 3]
    fb = robot.frame_pose("right_finger_b", q)[:3, 3]
    # finger pivots 0.085 m beyond the wrist centre, +-0.045 m along the tool's y axis
    np.testing.assert_allclose(fa - fb, 0.09 * T[:3, 1], atol=1e-12)
    np.testing.assert_allclose((fa + fb) / 2, wrist + 0.085 * T[:3, 2], atol=1e-12)
    grip = robot.frame_pose("right_grip_center", q)
    np.testing.assert_allclose(grip[:3, 3], wrist + 0.130 * T[:3, 2], atol=1e-12)


def test_gripper_opening_range_is_the_assumed_010_m():
    model = pin.buildModelFromUrdf(str(justina_urdf()))
    j = model.getJointId("right_finger_a_joint")
    lo, hi = model.lowerPositionLimit[model.idx_qs[j]], model.upperPositionLimit[model.idx_qs[j]]

    def tip_y(a):
        return 0.045 - 0.09 * math.sin(a)

    assert 2 * tip_y(lo) - 0.012 == pytest.approx(0.10)  # between the inner faces
    assert 2 * tip_y(hi) == pytest.approx(0.0, abs=1e-12)


def test_camera_pose_is_an_optical_frame_on_the_head(robot):
    T = robot.camera_pose(0.0, 0.0)
    assert T[:3, 3] == pytest.approx([0.0, 0.0, 0.80 + 0.60 + 0.055 + 0.08], abs=1e-3)
    assert T[:3, 2] @ [1, 0, 0] > 0.999  # z forward
    assert T[:3, 1] @ [0, 0, -1] > 0.999  # y down
    assert T[:3, 0] @ [0, -1, 0] > 0.999  # x right
    down = robot.camera_pose(0.0, 0.7)
    assert down[2, 2] == pytest.approx(-math.sin(0.7), abs=2e-3)  # positive tilt looks down
    left = robot.camera_pose(0.5, 0.0)
    assert left[1, 2] == pytest.approx(math.sin(0.5), abs=2e-3)


def test_camera_pose_rejects_angles_outside_limits(robot):
    with pytest.raises(InvalidInput, match=r"pan=3.0, tilt=0.0 outside the limits"):
        robot.camera_pose(3.0, 0.0)
    with pytest.raises(InvalidInput, match="must be finite"):
        robot.camera_pose(0.0, float("nan"))


@pytest.mark.parametrize(
    "q, match",
    [
        (np.zeros(6), r"must have shape \(7,\) .* got shape \(6,\)"),
        (np.zeros((7, 1)), r"got shape \(7, 1\)"),
        ([0, 0, 0, np.nan, 0, 0, 0], r"NaN or inf at \['right_arm_j4'\]"),
        ([0, 0, 0, 0, 0, 0, np.inf], r"NaN or inf at \['right_arm_j7'\]"),
        (["a"] * 7, "not a numeric joint vector"),
    ],
)
def test_bad_joint_vectors_are_rejected_with_the_value(robot, q, match):
    with pytest.raises(InvalidInput, match=match):
        robot.fk(q)
    with pytest.raises(InvalidInput, match=match):
        robot.jacobian(q)


def test_unknown_frame_names_suggest_close_ones(robot):
    with pytest.raises(UnknownFrame, match=r"unknown frame 'right_tol'.*did you mean 'right_tool'"):
        robot.frame_pose("right_tol", np.zeros(7))
    with pytest.raises(UnknownFrame, match="unknown frame 'gripper'"):
        load_robot(tip="gripper")


def test_missing_and_malformed_urdf(tmp_path):
    with pytest.raises(ModelError, match=r"URDF file not found: '.*nope.urdf'"):
        load_robot(urdf=tmp_path / "nope.urdf", tip="tool")
    bad = tmp_path / "bad.urdf"
    bad.write_text('<robot name="x"><link name="a"></robot>')
    with pytest.raises(ModelError, match=r"malformed URDF '.*bad.urdf': mismatched tag"):
        load_robot(urdf=bad, tip="a")
    notrobot = tmp_path / "scene.urdf"
    notrobot.write_text("<scene/>")
    with pytest.raises(ModelError, match=r"root element is <scene>, not <robot>"):
        load_robot(urdf=notrobot, tip="a")
    with pytest.raises(InvalidInput, match=r"tip= \(the tool frame\) is required"):
        load_robot(urdf=justina_urdf())
    with pytest.raises(InvalidInput, match="arm must be one of"):
        load_robot(arm="middle")


def _planar_urdf(tmp_path, second_type="revolute"):
    limit = '<limit lower="-2" upper="2" effort="1" velocity="1"/>'
    text = f"""<robot name="planar">
      <link name="base"/><link name="l1"/><link name="l2"/><link name="tip"/>
      <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
        <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>{limit}</joint>
      <joint name="j2" type="{second_type}"><parent link="l1"/><child link="l2"/>
        <origin xyz="0.3 0 0"/><axis xyz="0 0 1"/>{limit}</joint>
      <joint name="jt" type="fixed"><parent link="l2"/><child link="tip"/>
        <origin xyz="0.2 0 0"/></joint>
    </robot>"""
    path = tmp_path / "planar.urdf"
    path.write_text(text)
    return path


def test_any_serial_arm_loads(tmp_path):
    r = load_robot(urdf=_planar_urdf(tmp_path), tip="tip")
    assert r.nq == 2 and r.arm is None and r.dh is None
    T = r.fk([math.pi / 2, 0.0])
    np.testing.assert_allclose(T[:3, 3], [0, 0.5, 0.1], atol=1e-12)
    np.testing.assert_allclose(r.fk_batch([[math.pi / 2, 0.0]])[0], T, atol=1e-12)
    # a base in the middle of the chain locks the joints above it
    r2 = load_robot(urdf=_planar_urdf(tmp_path), base="l1", tip="tip")
    assert r2.nq == 1
    np.testing.assert_allclose(r2.fk([0.0])[:3, 3], [0.5, 0, 0], atol=1e-12)
    with pytest.raises(InvalidInput, match="has no DH description"):
        r.dh_fk([0, 0])
    with pytest.raises(InvalidInput, match="no pan/tilt head"):
        r.camera_pose()


def test_chain_topology_errors(tmp_path):
    path = _planar_urdf(tmp_path)
    with pytest.raises(InvalidInput, match="tip frame 'l1' is not below base frame 'l2'"):
        load_robot(urdf=path, base="l2", tip="l1")
    with pytest.raises(InvalidInput, match="no joint between base frame 'l2'"):
        load_robot(urdf=path, base="l2", tip="tip")
    cont = _planar_urdf(tmp_path, "continuous")
    with pytest.raises(InvalidInput, match="joint 'j2' .* is not a bounded revolute"):
        load_robot(urdf=cont, tip="tip")
    with pytest.raises(UnknownFrame, match="locked joint 'j9' does not exist"):
        load_robot(tip="right_tool", locked={"j9": 0.0})
    with pytest.raises(InvalidInput, match="locked joint 'right_arm_j2' is on the chain"):
        load_robot(tip="right_tool", locked={"right_arm_j2": 0.0})


def test_locked_joints_take_their_values(robot):
    r = load_robot(locked={"head_pan": 0.4, "head_tilt": 0.2})
    assert r.joint_names == robot.joint_names
    np.testing.assert_allclose(r.frame_pose("camera_optical", np.zeros(7)),
                               robot.camera_pose(0.4, 0.2), atol=1e-12)
    head = load_robot(tip="camera_optical", locked={"right_arm_j1": 0.3})
    assert head.joint_names == ("head_pan", "head_tilt")
    np.testing.assert_allclose(head.fk([0.4, 0.2]), robot.camera_pose(0.4, 0.2), atol=1e-12)


def test_committed_urdf_is_what_the_generator_writes(tmp_path, monkeypatch):
    gen = runpy.run_path(str(REPO / "models" / "make_justina_urdf.py"))
    assert gen["build"]() == (REPO / "models" / "justina.urdf").read_text()
