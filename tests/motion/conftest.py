"""A side grasp of a juice box on a table in front of Justina's right arm.

The configurations are inputs (joint angles found once by inverse kinematics
for the poses in ``POSES``); ``test_scene_poses`` checks them against FK.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

OBJECT_CENTRE = np.array([0.40, -0.25, 0.80])
OBJECT_EXTENTS = np.array([0.06, 0.06, 0.10])
TABLE_PLANE = (np.array([0.0, 0.0, 1.0]), -0.75)
TABLE_BOX_CENTRE = np.array([0.55, -0.10, 0.725])
TABLE_BOX_EXTENTS = np.array([0.60, 1.00, 0.05])


def side_pose(p) -> np.ndarray:
    """Tool pose approaching along +x (base), closing along +y, at ``p``."""
    T = np.eye(4)
    z, y = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    T[:3, :3] = np.column_stack([np.cross(y, z), y, z])
    T[:3, 3] = p
    return T


POSES = {
    "home": side_pose([0.25, -0.25, 0.90]),
    "pregrasp": side_pose(OBJECT_CENTRE - [0.10, 0, 0]),
    "grasp": side_pose(OBJECT_CENTRE),
    "lift": side_pose(OBJECT_CENTRE + [0, 0, 0.08]),
    "retreat": side_pose(OBJECT_CENTRE + [-0.10, 0, 0.08]),
}
Q = {
    "home": [-0.417789, 0.324319, -0.159001, 2.036239, -1.381537, -0.281014, -1.533336],
    "pregrasp": [0.046421, 0.675722, -1.030036, 1.541704, -1.546426, -1.000429, -0.883208],
    "grasp": [0.263053, 0.549962, -0.967861, 1.283524, -1.534974, -0.801981, -0.819703],
    "lift": [0.077368, 0.401366, -0.378472, 1.635708, -1.201273, -0.373603, -1.536765],
    "retreat": [-0.263053, 0.268571, -0.14564, 1.871624, -1.378053, -0.213964, -1.545473],
}


@dataclass(frozen=True)
class FakePlan:
    """The fields of a grasp plan that the motion stage reads."""

    q_pregrasp: np.ndarray
    q: np.ndarray
    q_lift: np.ndarray
    q_retreat: np.ndarray | None = None
    success: bool = True


@dataclass(frozen=True)
class FakeObject:
    frame: np.ndarray
    extents: np.ndarray


@dataclass(frozen=True)
class FakePlane:
    normal: np.ndarray
    offset: float


TOL = 1e-6


def dense_path(geom, path, step: float = 0.002):
    """Configurations (N, nq) along each straight line of the polyline ``path``, close
    enough that no shape of ``geom`` moves more than ``step`` m between two."""
    for qa, qb in zip(path[:-1], path[1:], strict=True):
        n = int(np.ceil(np.abs(qb - qa) @ geom.reach() / step)) + 1
        yield qa + np.linspace(0, 1, n + 1)[:, None] * (qb - qa)


def assert_within_limits(robot, traj, dt: float = 0.004) -> None:
    """Sampled positions, velocities, accelerations and jerks within the limits."""
    t, q, qd, qdd = traj.sample_states(dt)
    assert np.all(q >= robot.lower - TOL) and np.all(q <= robot.upper + TOL)
    for seg in traj.segments:
        inside = (t >= seg.t_start) & (t <= seg.t_end)
        if seg.is_hold:
            assert np.all(qd[inside] == 0.0)
            continue
        assert np.all(np.abs(qd[inside]) <= seg.velocity_limit * (1 + TOL) + TOL)
        assert np.all(np.abs(qdd[inside]) <= seg.acceleration_limit * (1 + TOL) + TOL)
        # jerk: a piecewise-linear acceleration's slope between samples is bounded by it
        ts = np.linspace(seg.t_start, seg.t_end, 400)
        acc = traj.states_at(ts)[2]
        jerk = np.diff(acc, axis=0) / np.diff(ts)[:, None]
        assert np.all(np.abs(jerk) <= seg.jerk_limit * (1 + 1e-4) + TOL)


@pytest.fixture(scope="session")
def scene_q():
    return {k: np.array(v) for k, v in Q.items()}


@pytest.fixture(scope="session")
def pick_plan(scene_q):
    return FakePlan(scene_q["pregrasp"], scene_q["grasp"], scene_q["lift"], scene_q["retreat"])


@pytest.fixture(scope="session")
def juice_box():
    F = np.eye(4)
    F[:3, 3] = OBJECT_CENTRE
    return FakeObject(F, OBJECT_EXTENTS.copy())


@pytest.fixture(scope="session")
def table_plane():
    return FakePlane(*TABLE_PLANE)


@pytest.fixture(scope="session")
def table_box():
    F = np.eye(4)
    F[:3, 3] = TABLE_BOX_CENTRE
    return FakeObject(F, TABLE_BOX_EXTENTS.copy())
