"""Input checks: finite rigid poses, vectors and counts, with the value in the message."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from optgrasp.errors import InvalidInput
from optgrasp.viz import checks

quats = st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda v: np.linalg.norm(v) > 0.1)
points = st.lists(st.floats(-10, 10), min_size=3, max_size=3)


def pose(q, p):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(q).as_matrix()
    T[:3, 3] = p
    return T


@settings(max_examples=50, deadline=None)
@given(quats, points)
def test_rigid_poses_pass(q, p):
    np.testing.assert_array_equal(checks.pose(pose(q, p), "T"), pose(q, p))


@settings(max_examples=50, deadline=None)
@given(quats, points, st.integers(0, 15), st.sampled_from([np.nan, np.inf, -np.inf]))
def test_non_finite_entries_are_named(q, p, k, bad):
    T = pose(q, p)
    T.flat[k] = bad
    with pytest.raises(InvalidInput, match="obj.frame contains NaN or inf"):
        checks.pose(T, "obj.frame")


@settings(max_examples=30, deadline=None)
@given(quats, points)
def test_mirrors_and_scaling_are_not_poses(q, p):
    T = pose(q, p)
    M = T.copy()
    M[:3, 0] *= -1
    with pytest.raises(InvalidInput, match=r"T rotation is a reflection \(det < 0\)"):
        checks.pose(M, "T")
    S = T.copy()
    S[:3, :3] *= 1.1
    with pytest.raises(InvalidInput, match="T rotation is not orthonormal"):
        checks.pose(S, "T")


def test_other_pose_errors():
    with pytest.raises(InvalidInput,
                       match=r"T must be a 4x4 homogeneous transform, got shape \(3, 4\)"):
        checks.pose(np.zeros((3, 4)), "T")
    T = np.eye(4)
    T[3, 0] = 1
    with pytest.raises(InvalidInput, match=r"T last row must be \[0, 0, 0, 1\]"):
        checks.pose(T, "T")
    with pytest.raises(InvalidInput, match="T is not a numeric 4x4 pose: 'eye'"):
        checks.pose("eye", "T")


def test_vectors_positives_and_counts():
    np.testing.assert_array_equal(checks.vector([1, 2, 3], "v", 3), [1.0, 2.0, 3.0])
    with pytest.raises(InvalidInput, match=r"v must have 3 entries, got 2: \[1\., 2\.\]"):
        checks.vector([1, 2], "v", 3)
    with pytest.raises(InvalidInput, match="v contains NaN or inf"):
        checks.vector([1, np.inf], "v")
    assert checks.positive("2.5", "x") == 2.5
    for bad in (0, -1, np.nan, "a", None):
        with pytest.raises(InvalidInput, match="x must be a positive number"):
            checks.positive(bad, "x")
    assert checks.count(np.int64(3), "n") == 3
    for bad in (0, 2.0, True, "3"):
        with pytest.raises(InvalidInput, match="n must be an integer >= 1"):
            checks.count(bad, "n")
