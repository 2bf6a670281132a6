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


def _random_pose(rng):
    import pinocchio as pin

    T = pin.SE3.Random().homogeneous
    T[:3, 3] = rng.uniform(-1, 1, 3)
    return T


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_one_pose_error_is_pinocchios_log_and_its_norms_agree(seed):
    import pinocchio as pin

    from optgrasp.poses import pose_error, pose_errors, pose_errors_batch

    rng = np.random.default_rng(seed)
    pin.seed(seed % (2**31))
    T, G = _random_pose(rng), _random_pose(rng)
    e = pose_error(T, G)
    # the error moves T onto G: exp of the rotation part applied to T's rotation gives G's
    assert np.allclose(pin.exp3(e[3:]) @ T[:3, :3], G[:3, :3], atol=1e-9)
    assert np.allclose(T[:3, 3] + e[:3], G[:3, 3])
    pe, oe = pose_errors(T, G)
    assert pe == pytest.approx(np.linalg.norm(e[:3])) and oe == pytest.approx(
        np.linalg.norm(e[3:]), abs=1e-9)
    pb, ob = pose_errors_batch(np.stack([T, G]), np.stack([G, G]))
    assert pb[0] == pytest.approx(pe) and ob[0] == pytest.approx(oe, abs=1e-9)
    assert pb[1] == 0.0 and ob[1] == pytest.approx(0.0, abs=1e-7)
