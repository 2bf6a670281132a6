import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from optgrasp.errors import InvalidInput
from optgrasp.ik.result import IKResult, IKStatus, check_target
from optgrasp.poses import pose_errors, rotation_angle


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@given(st.floats(-math.pi + 1e-6, math.pi - 1e-6))
def test_rotation_angle_is_exact(a):
    assert rotation_angle(np.eye(3), rot_z(a)) == pytest.approx(abs(a), abs=1e-12)


def test_rotation_angle_resolves_tiny_angles():
    assert rotation_angle(np.eye(3), rot_z(1e-9)) == pytest.approx(1e-9, rel=1e-6)


def test_pose_errors():
    T = np.eye(4)
    T2 = np.eye(4)
    T2[:3, :3] = rot_z(0.2)
    T2[:3, 3] = (0.3, 0.4, 0.0)
    pe, oe = pose_errors(T, T2)
    assert pe == pytest.approx(0.5) and oe == pytest.approx(0.2)


def test_valid_target_passes():
    T = np.eye(4)
    T[:3, :3] = rot_z(1.0)
    np.testing.assert_array_equal(check_target(T), T)


def test_valid_target_is_copied_and_a_huge_translation_still_passes():
    T = np.eye(4)
    out = check_target(T)
    out[0, 3] = 1.0
    assert T[0, 3] == 0.0
    T[:2, 3] = 1e308                      # the fast check's sum overflows: the careful one
    np.testing.assert_array_equal(check_target(T), T)


def test_pose_errors_match_rotation_angle_and_the_distance():
    rng = np.random.default_rng(3)
    for _ in range(50):
        A, B = np.eye(4), np.eye(4)
        A[:3, :3], B[:3, :3] = rot_z(rng.uniform(-3, 3)), rot_z(rng.uniform(-3, 3))
        A[:3, :3] = A[:3, :3][[1, 2, 0]][:, [1, 2, 0]] @ rot_z(0.3)
        A[:3, 3], B[:3, 3] = rng.normal(size=3), rng.normal(size=3)
        pe, oe = pose_errors(A, B)
        assert pe == pytest.approx(float(np.linalg.norm(A[:3, 3] - B[:3, 3])), abs=1e-15)
        assert oe == pytest.approx(rotation_angle(A[:3, :3], B[:3, :3]), abs=1e-15)


@pytest.mark.parametrize("target, match", [
    (np.eye(3), r"4x4 .* shape \(3, 3\)"),
    (np.full((4, 4), np.nan), "NaN or inf"),
    (np.where(np.eye(4) > 0, 1.0, np.array([[0, 0, 0, np.inf]] * 4)), "NaN or inf"),
    ("pose", "not a numeric 4x4 pose"),
    (np.diag([2.0, 1.0, 1.0, 1.0]), "not orthonormal"),
    (np.diag([1.0, 1.0, -1.0, 1.0]), "reflection"),
    (np.vstack([np.eye(4)[:3], [0.0, 0.0, 1.0, 1.0]]), "last row must be"),
])
def test_bad_targets_are_rejected(target, match):
    with pytest.raises(InvalidInput, match=match):
        check_target(target)


def test_success_follows_status():
    common = dict(q=None, position_error=math.inf, orientation_error=math.inf, cost=math.inf,
                  iterations=0, time_s=0.0, method="x")
    assert IKResult(IKStatus.SOLVED, **common).success
    assert not IKResult(IKStatus.UNREACHABLE, **common).success
    assert not IKResult(IKStatus.NO_CONVERGENCE, **common).success
