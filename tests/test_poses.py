import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.errors import InvalidInput
from optgrasp.poses import check_pose


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda v: np.linalg.norm(v) > 0.1),
       st.lists(st.floats(-2, 2), min_size=3, max_size=3))
def test_rigid_transforms_pass_unchanged(quat, position):
    import pinocchio as pin

    x, y, z, w = np.asarray(quat) / np.linalg.norm(quat)
    T = np.eye(4)
    T[:3, :3] = pin.Quaternion(w, x, y, z).toRotationMatrix()
    T[:3, 3] = position
    out = check_pose(T.tolist(), "T", tol=1e-9)
    np.testing.assert_array_equal(out, T)
    assert out.dtype == np.float64


@pytest.mark.parametrize("T, match", [
    ("pose", r"T is not a numeric 4x4 pose: 'pose'"),
    (np.eye(3), r"T must be a 4x4 homogeneous transform, got shape \(3, 3\)"),
    (np.full((4, 4), np.inf), r"T contains NaN or inf"),
    (np.diag([1.0, 1.0, 1.0, 2.0]), r"T last row must be \[0, 0, 0, 1\], got \[0., 0., 0., 2.\]"),
    (np.diag([1.0, 1.001, 1.0, 1.0]),
     r"T rotation is not orthonormal \(max \|R\^T R - I\| = 0.002"),
    (np.diag([1.0, -1.0, 1.0, 1.0]), r"T rotation is a reflection \(det < 0\)"),
])
def test_bad_poses_are_named(T, match):
    with pytest.raises(InvalidInput, match=match):
        check_pose(T, "T")


def test_tolerance():
    T = np.diag([1.0, 1.00001, 1.0, 1.0])
    assert check_pose(T, "T", tol=1e-4) is not T
    with pytest.raises(InvalidInput, match="not orthonormal"):
        check_pose(T, "T", tol=1e-6)
