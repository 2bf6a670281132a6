"""The robot drawn from the URDF's visual primitives, posed like the kinematics."""

from __future__ import annotations

import meshcat
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.errors import InvalidInput, UnknownFrame
from optgrasp.viz.recorder import SceneRecorder
from optgrasp.viz.robot import RobotView, check_robot


@pytest.fixture(scope="module")
def view(robot):
    return RobotView(robot)


def q_in_limits(robot):
    return st.lists(st.floats(0, 1), min_size=robot.nq, max_size=robot.nq).map(
        lambda u: robot.lower + np.array(u) * (robot.upper - robot.lower))


def test_every_visual_primitive_is_drawn(robot, view):
    geom = pin.buildGeomFromUrdf(robot.full_model, str(robot.urdf), pin.GeometryType.VISUAL)
    rec = SceneRecorder()
    view.draw(meshcat.Visualizer(window=rec)["robot"], np.zeros(robot.nq))
    objects = [p for p in rec.paths() if rec.decoded(p)["object"] is not None]
    assert view.skipped == []
    assert len(objects) == len(geom.geometryObjects)
    # the URDF's materials come through: orange fingers, dark servos
    colors = {rec.decoded(p)["object"]["object"]["materials"][0]["color"] for p in objects}
    assert 0xD9731A in colors  # finger 0.85 0.45 0.10
    assert 0x1F1F1F in colors  # dynamixel 0.12 0.12 0.12


def test_only_the_arm_moves(robot, view):
    names = {robot.full_model.names[j] for j in view.moving_ids}
    assert set(robot.joint_names) <= names
    assert not any(n.startswith(("left_", "head_")) for n in names)


@settings(max_examples=25, deadline=None)
@given(data=st.data())
def test_link_poses_match_robot_frames(robot, view, data):
    q = data.draw(q_in_limits(robot))
    poses = view.poses(q)
    for k in (1, 4, 7):
        np.testing.assert_allclose(poses[f"right_arm_j{k}"],
                                   robot.frame_pose(f"right_arm_link{k}", q), atol=1e-9)
    view.check_consistent(q)


def test_drawn_transform_is_the_pose(robot, view):
    rec = SceneRecorder()
    q = np.full(robot.nq, 0.3)
    view.draw(meshcat.Visualizer(window=rec)["robot"], q)
    m = np.array(rec.decoded("/meshcat/robot/right_arm_j7")["transform"]["matrix"]).reshape(4, 4).T
    np.testing.assert_allclose(m, robot.frame_pose("right_arm_link7", q), atol=1e-6)


def test_locked_joints(robot):
    # the head does not carry the right arm: locking it elsewhere keeps the tool in place
    RobotView(robot, locked={"head_pan": 0.5}).check_consistent(np.zeros(robot.nq))
    with pytest.raises(UnknownFrame, match="locked joint 'elbow' does not exist"):
        RobotView(robot, locked={"elbow": 0.1})


def test_a_drawing_that_disagrees_with_fk_is_reported(robot):
    view = RobotView(robot)
    view.check_consistent(np.linspace(0.1, 0.7, robot.nq))
    view.q_index = view.q_index[::-1].copy()  # a wrong joint map draws another pose
    with pytest.raises(InvalidInput, match="differs from robot.fk"):
        view.check_consistent(np.linspace(0.1, 0.7, robot.nq))


def test_bad_q_is_rejected(robot, view):
    q = np.zeros(robot.nq)
    q[2] = np.nan
    with pytest.raises(InvalidInput, match="NaN or inf at \\['right_arm_j3'\\]"):
        view.poses(q)


def test_not_a_robot():
    with pytest.raises(InvalidInput, match="robot must be an optgrasp Robot .* got str"):
        check_robot("justina")


def panda_urdf():
    import glob
    import site

    for root in site.getsitepackages():
        hits = glob.glob(f"{root}/cmeel.prefix/share/example-robot-data/robots/"
                         "panda_description/urdf/panda.urdf")
        if hits:
            return hits[0]
    return None


def test_a_urdf_with_meshes():
    from optgrasp.robot import load_robot

    urdf = panda_urdf()
    if urdf is None:
        pytest.skip("example-robot-data's Panda is not installed")
    panda = load_robot(urdf=urdf, tip="panda_hand_tcp",
                       locked={"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0})
    view = RobotView(panda, geometry="collision")
    assert view.skipped == []
    rec = SceneRecorder()
    q = 0.5 * (panda.lower + panda.upper)
    view.draw(meshcat.Visualizer(window=rec)["robot"], q)
    geoms = [rec.decoded(p)["object"]["object"]["geometries"][0] for p in rec.paths()
             if rec.decoded(p)["object"] is not None]
    stl = [g for g in geoms if g["type"] == "_meshfile" and g["format"] == "stl"]
    assert len(stl) >= 7
    np.testing.assert_allclose(view.poses(q)["panda_joint4"], panda.frame_pose("panda_link4", q),
                               atol=1e-9)
    with pytest.raises(InvalidInput,
                       match="geometry must be one of \\['collision', 'visual'\\], got 'mesh'"):
        RobotView(panda, geometry="mesh")
