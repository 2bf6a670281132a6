"""Fixtures for the grasp tests: the robot once per session, true boxes as perceived objects."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from optgrasp.grasp import objective
from optgrasp.robot import load_robot

TABLE_Z = 0.75


def box_pose(x: float, y: float, yaw: float, height: float, table_z: float = TABLE_Z):
    """4x4 pose of a box's centre standing on the table (base frame)."""
    c, s = math.cos(yaw), math.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = [x, y, table_z + height / 2]
    return T


def true_object(size, x=0.38, y=-0.22, yaw=0.0, shape="box", n_points=100):
    """A DetectedObject-like view of a true box: frame, extents, points, PCA-like axes."""
    size = np.asarray(size, dtype=float)
    T = box_pose(x, y, yaw, float(size[2]))
    pts = np.tile(T[:3, 3], (n_points, 1))
    axes = (T[:3, :3] * (size / math.sqrt(12.0))).T
    return SimpleNamespace(frame=T, extents=size, points=pts, shape=shape,
                           radius=size[0] / 2 if shape == "cylinder" else 0.0,
                           centroid=T[:3, 3].copy(), axes=axes, box_centre=T[:3, 3].copy())


@pytest.fixture(scope="session")
def robot():
    return load_robot()


@pytest.fixture(scope="session")
def make_object():
    return true_object


@pytest.fixture(scope="session")
def make_box_pose():
    return box_pose


@pytest.fixture(scope="session")
def cost_model(robot):
    """A grasp objective for ``robot`` with every term weighted:
    ``cost_model(q_current=None, upright=False)``."""

    def make(q_current=None, upright=False):
        n = robot.nq
        lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
        return objective.CostModel(np.full(n, 0.5), np.zeros(n), q_current, 0.3, 0.4, 0.2,
                                   0.1, 0.2, 0.5 * (lo + hi), 0.5 * (hi - lo), 0.05, 0.06,
                                   upright=upright)

    return make
