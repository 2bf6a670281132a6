"""Trajectories as meshcat animations, and their input checks."""

from __future__ import annotations

import numpy as np
import pytest

from optgrasp.errors import InvalidInput
from optgrasp.viz.animation import sample_trajectory
from optgrasp.viz.scene import SceneView


def clips(view):
    anim = view.recorder.decoded("/")["animation"]
    return {a["path"]: a["clip"] for a in anim["animations"]}


def test_animation_keyframes_follow_the_trajectory(robot, standins):
    traj = standins.LinearTrajectory(standins.Q_PREGRASP, standins.Q_GRASP, 2.0)
    view = SceneView()
    view.add_robot(robot, traj.q0)
    view.add_trajectory(traj, fps=10)
    c = clips(view)
    assert set(c) == {f"/meshcat/optgrasp/robot/{robot.full_model.names[j]}"
                      for j in view.robot_view.moving_ids}
    clip = c["/meshcat/optgrasp/robot/right_arm_j7"]
    assert clip["fps"] == 10
    pos = next(t for t in clip["tracks"] if t["name"] == ".position")
    assert [k["time"] for k in pos["keys"]] == pytest.approx(np.arange(21))
    np.testing.assert_allclose(pos["keys"][-1]["value"],
                               robot.frame_pose("right_arm_link7", standins.Q_GRASP)[:3, 3],
                               atol=1e-9)
    np.testing.assert_allclose(pos["keys"][0]["value"],
                               robot.frame_pose("right_arm_link7", standins.Q_PREGRASP)[:3, 3],
                               atol=1e-9)
    assert view.n_frames == 21 and view.duration == pytest.approx(2.0)


def test_a_real_pick_trajectory(robot, standins):
    from optgrasp.motion import plan_motion

    traj = plan_motion(robot, np.zeros(robot.nq), [standins.Q_PREGRASP, standins.Q_GRASP])
    view = SceneView()
    view.add_robot(robot)
    view.add_trajectory(traj)
    rot = next(t for t in clips(view)["/meshcat/optgrasp/robot/right_arm_j4"]["tracks"]
               if t["name"] == ".quaternion")
    assert len(rot["keys"]) == view.n_frames == traj.sample(1 / 30)[0].size
    assert rot["keys"][-1]["time"] == pytest.approx(traj.duration * 30)


def test_trajectory_with_nan_is_named(robot, standins):
    t = np.linspace(0, 1, 5)
    q = np.zeros((5, robot.nq))
    q[3, 1] = np.nan
    with pytest.raises(InvalidInput, match=r"trajectory q at sample 3 \(t = 0\.750 s\) is nan "
                                           r"for joint 'right_arm_j2'"):
        sample_trajectory(standins.ArrayTrajectory(t, q), robot.nq, robot.joint_names)
    t[2] = np.nan
    with pytest.raises(InvalidInput, match="trajectory time at sample 2 is nan"):
        sample_trajectory(standins.ArrayTrajectory(t, np.zeros((5, robot.nq))), robot.nq,
                          robot.joint_names)


def test_bad_trajectories_are_rejected(robot, standins):
    names, nq = robot.joint_names, robot.nq
    with pytest.raises(InvalidInput, match=r"sample q must have shape \(5, 7\), got \(5, 6\)"):
        sample_trajectory(standins.ArrayTrajectory(np.linspace(0, 1, 5), np.zeros((5, 6))), nq,
                          names)
    with pytest.raises(InvalidInput, match="times decrease at sample 2"):
        sample_trajectory(standins.ArrayTrajectory(np.array([0, 0.5, 0.2]), np.zeros((3, nq))),
                          nq, names)
    with pytest.raises(InvalidInput, match="must have .duration and .sample"):
        sample_trajectory(np.zeros((5, nq)), nq, names)
    with pytest.raises(InvalidInput,
                       match="trajectory.duration must be finite and >= 0 s, got nan"):
        sample_trajectory(standins.LinearTrajectory(np.zeros(nq), np.zeros(nq), float("nan")),
                          nq, names)
    with pytest.raises(InvalidInput, match="fps must be a positive number, got -5"):
        sample_trajectory(standins.LinearTrajectory(np.zeros(nq), np.zeros(nq), 1.0), nq, names,
                          fps=-5)
    with pytest.raises(InvalidInput, match="exceeds 18000 frames"):
        sample_trajectory(standins.LinearTrajectory(np.zeros(nq), np.zeros(nq), 1e4), nq, names)


def test_trajectory_needs_a_robot(standins):
    with pytest.raises(InvalidInput, match="a trajectory needs a robot"):
        SceneView().add_trajectory(standins.LinearTrajectory(np.zeros(7), np.zeros(7), 1.0))
