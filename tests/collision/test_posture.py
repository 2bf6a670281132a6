from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.collision.geometry import HalfSpace, arm_geometry, link_frames, plane_clearance
from optgrasp.collision.posture import posture_kernel
from optgrasp.collision.selfcollision import self_collision
from optgrasp.robot import load_robot


@pytest.fixture(scope="module", params=["right", "left"])
def robot(request):
    return load_robot(arm=request.param)


def _numpy(robot, Q, normal, offset):
    """The same three answers from the numpy forward kinematics and checks."""
    kin, geom = link_frames(robot), arm_geometry(robot)
    frames = kin.joints(Q)
    poses = geom.poses_of(frames)
    return (kin.tool_of(frames), plane_clearance(geom.shapes, poses, HalfSpace(normal, offset)),
            self_collision(robot).bounds(Q))


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3),
       st.floats(-1.2, 0.2))
def test_the_kernel_agrees_with_the_numpy_checks(robot, seed, nx, ny, offset):
    Q = robot.random_q(3, np.random.default_rng(seed))
    normal = np.array([nx, ny, 1.0]) / np.linalg.norm([nx, ny, 1.0])
    post = posture_kernel(robot)(Q, normal, offset)
    tool, clearance, bounds = _numpy(robot, Q, normal, offset)
    np.testing.assert_allclose(post.tool, tool, atol=1e-12)
    np.testing.assert_allclose(post.clearance, clearance, atol=1e-12)
    np.testing.assert_allclose(post.bounds, bounds, atol=1e-12)


@pytest.mark.parametrize("n", [1, 16, 17, 35])
def test_any_number_of_configurations_is_posed_row_by_row(robot, n):
    Q = robot.random_q(n, np.random.default_rng(n))
    normal = np.array([0.0, 0.0, 1.0])
    post = posture_kernel(robot)(Q, normal, -0.7)
    assert post.tool.shape == (n, 4, 4)
    assert post.clearance.shape == (n, len(arm_geometry(robot).shapes))
    for i in (0, n - 1):
        one = posture_kernel(robot)(Q[i:i + 1], normal, -0.7)
        np.testing.assert_array_equal(one.clearance[0], post.clearance[i])
        np.testing.assert_array_equal(one.tool[0], post.tool[i])
