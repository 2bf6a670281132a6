import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.dh import JUSTINA_ARM, DHChain, DHRow, dh_transforms, mirror_pose
from optgrasp.errors import InvalidInput

angles = st.floats(-np.pi, np.pi, allow_nan=False)


def test_stretched_arm_at_zero_is_0731_m_along_x():
    T = JUSTINA_ARM.fk(np.zeros(7))
    np.testing.assert_allclose(T[:3, 3], [0.731, 0, 0], atol=1e-12)
    np.testing.assert_allclose(T[:3, 2], [1, 0, 0], atol=1e-12)  # approach along x


def test_wrist_centre_is_frame_5_and_tool_is_0165_beyond_it():
    rng = np.random.default_rng(1)
    q = JUSTINA_ARM.random_configurations(50, rng)
    F = JUSTINA_ARM.frames(q)
    wrist = F[:, 5, :3, 3]
    np.testing.assert_allclose(F[:, 6, :3, 3], wrist, atol=1e-12)  # spherical wrist
    tool = F[:, 7]
    np.testing.assert_allclose(tool[:, :3, 3] - 0.165 * tool[:, :3, 2], wrist, atol=1e-12)
    np.testing.assert_allclose(JUSTINA_ARM.fk(q), tool, atol=1e-12)


def test_vectorised_fk_matches_one_at_a_time():
    rng = np.random.default_rng(2)
    q = JUSTINA_ARM.random_configurations(20, rng).reshape(4, 5, 7)
    batch = JUSTINA_ARM.fk(q)
    assert batch.shape == (4, 5, 4, 4)
    for i in range(4):
        for j in range(5):
            np.testing.assert_allclose(batch[i, j], JUSTINA_ARM.fk(q[i, j]), atol=1e-14)


@settings(max_examples=50, deadline=None)
@given(st.floats(-3, 3), st.floats(-1, 1), st.floats(-1, 1), st.floats(-3, 3))
def test_dh_transform_is_rigid(theta, d, a, alpha):
    T = dh_transforms(theta, d, a, alpha)
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)
    np.testing.assert_allclose(T[3], [0, 0, 0, 1])


@settings(max_examples=50, deadline=None)
@given(st.lists(angles, min_size=7, max_size=7))
def test_mirror_pose_is_a_proper_rigid_transform_and_an_involution(q):
    T = JUSTINA_ARM.fk(np.array(q))
    M = mirror_pose(T)
    assert np.linalg.det(M[:3, :3]) == pytest.approx(1.0)
    assert M[1, 3] == pytest.approx(-T[1, 3])
    np.testing.assert_allclose(mirror_pose(M), T, atol=1e-15)


def test_limits_are_the_thesis_table():
    assert JUSTINA_ARM.lower == (-1.47, -0.21, -1.5707, -1.15, -1.5707, -1.35, -1.5707)
    assert JUSTINA_ARM.upper == (1.47, 1.25, 1.5707, 2.15, 1.5707, 1.50, 1.5707)


@pytest.mark.parametrize(
    "q, match",
    [
        (np.zeros(6), r"must have 7 entries .* got shape \(6,\)"),
        (np.zeros((3, 8)), r"got shape \(3, 8\)"),
        ([0, 0, np.nan, 0, 0, 0, 0], "NaN or inf"),
        ([0, 0, 0, np.inf, 0, 0, 0], "NaN or inf"),
        ("abc", "not numeric"),
    ],
)
def test_bad_joint_vectors_are_rejected(q, match):
    with pytest.raises(InvalidInput, match=match):
        JUSTINA_ARM.fk(q)


def test_chain_needs_matching_limits():
    with pytest.raises(InvalidInput, match="2 rows but 1 lower and 2 upper"):
        DHChain((DHRow(0, 1, 0), DHRow(0, 1, 0)), (0.0,), (1.0, 1.0))
    with pytest.raises(InvalidInput, match="at least one row"):
        DHChain((), (), ())
