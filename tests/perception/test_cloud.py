"""Point clouds: construction checks, back-projection, frames, file formats."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from optgrasp.errors import InvalidInput
from optgrasp.perception.cloud import (
    KINECT,
    Intrinsics,
    PointCloud,
    from_depth,
    load_cloud,
    save_npz,
)


def grid(h=4, w=5, seed=0):
    return np.random.default_rng(seed).uniform(-1, 1, (h, w, 3)).astype(np.float32)


def pose(rotvec, t):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, 3] = t
    return T


def test_organized_cloud_properties():
    pts = grid()
    pts[1, 2] = np.nan
    c = PointCloud(pts)
    assert c.organized and c.shape == (4, 5) and c.size == 20 and c.frame == "camera"
    assert c.valid.sum() == 19 and not c.valid[1, 2]
    assert np.array_equal(c.valid_indices, np.flatnonzero(c.valid))
    assert np.shares_memory(c.flat, c.points)


def test_point_with_one_nan_coordinate_is_invalid():
    pts = grid()
    pts[0, 0, 0] = np.nan
    assert not PointCloud(pts).valid[0, 0]


def test_float64_points_become_float32():
    c = PointCloud(grid().astype(np.float64))
    assert c.points.dtype == np.float32


@pytest.mark.parametrize(
    "points, match",
    [
        (np.zeros((4, 5, 2), np.float32), r"shape \(H, W, 3\) or \(N, 3\), got \(4, 5, 2\)"),
        (np.zeros((3,), np.float32), r"got \(3,\)"),
        (np.zeros((4, 3), np.int32), "floating point .* got dtype int32"),
        ([[0.0, 0.0, 1.0]], "numpy array, got list"),
    ],
)
def test_bad_points_are_rejected(points, match):
    with pytest.raises(InvalidInput, match=match):
        PointCloud(points)


def test_infinite_values_are_rejected():
    pts = grid()
    pts[0, 0, 2] = np.inf
    pts[1, 1, 0] = -np.inf
    with pytest.raises(InvalidInput, match="2 infinite values"):
        PointCloud(pts)


def test_bad_frame_colors_labels_fields():
    with pytest.raises(InvalidInput, match="frame must be one of .* got 'world'"):
        PointCloud(grid(), frame="world")
    with pytest.raises(InvalidInput, match=r"colors must have shape \(4, 5, 3\)"):
        PointCloud(grid(), colors=np.zeros((4, 5), np.uint8))
    with pytest.raises(InvalidInput, match="colors must be uint8"):
        PointCloud(grid(), colors=np.zeros((4, 5, 3), np.float32))
    with pytest.raises(InvalidInput, match=r"labels must have shape \(4, 5\)"):
        PointCloud(grid(), labels=np.zeros((5, 4), np.int32))
    with pytest.raises(InvalidInput, match="labels must be integers"):
        PointCloud(grid(), labels=np.zeros((4, 5), np.float32))
    with pytest.raises(InvalidInput, match="field 'intensity' has shape"):
        PointCloud(grid(), fields={"intensity": np.zeros(3)})


@settings(max_examples=25, deadline=None)
@given(
    rotvec=st.tuples(*[st.floats(-3, 3)] * 3),
    t=st.tuples(*[st.floats(-2, 2)] * 3),
)
def test_transform_then_inverse_restores_points(rotvec, t):
    pts = grid(6, 7)
    pts[2, 3] = np.nan
    T = pose(rotvec, t)
    c = PointCloud(pts, labels=np.arange(42).reshape(6, 7))
    moved = c.transform(T)
    assert moved.frame == "base" and moved.labels is c.labels
    back = moved.transform(np.linalg.inv(T), frame="camera")
    np.testing.assert_allclose(back.points, pts, atol=1e-5)
    assert not back.valid[2, 3]
    np.testing.assert_allclose(moved.points[1, 1], T[:3, :3] @ pts[1, 1] + T[:3, 3], atol=1e-5)


@pytest.mark.parametrize(
    "T, match",
    [
        (np.eye(3), r"4x4 homogeneous transform, got shape \(3, 3\)"),
        (np.diag([2.0, 1, 1, 1]), "rotation is not orthonormal"),
        (np.diag([1.0, 1, 1, 2]), "last row must be"),
        (np.full((4, 4), np.nan), "contains NaN or inf"),
    ],
)
def test_transform_rejects_bad_poses(T, match):
    with pytest.raises(InvalidInput, match=match):
        PointCloud(grid()).transform(T)


def test_from_depth_back_projects_through_the_pinhole():
    K = Intrinsics(fx=100.0, fy=120.0, cx=2.0, cy=1.5, width=5, height=4)
    depth = np.full((4, 5), 2.0)
    depth[0, 0] = 0.0
    depth[3, 4] = np.nan
    c = from_depth(depth, K)
    assert c.shape == (4, 5) and c.frame == "camera"
    assert not c.valid[0, 0] and not c.valid[3, 4] and c.valid.sum() == 18
    np.testing.assert_allclose(c.points[1, 4], [(4 - 2.0) / 100 * 2, (1 - 1.5) / 120 * 2, 2.0],
                               rtol=1e-6)


def test_from_depth_with_pose_is_in_base_frame():
    T = pose((0.1, -0.2, 0.3), (0.5, 0.0, 1.2))
    depth = np.full((480, 640), 1.5, np.float32)
    c = from_depth(depth, KINECT, T)
    assert c.frame == "base"
    cam = from_depth(depth, KINECT)
    np.testing.assert_allclose(c.points[100, 200], T[:3, :3] @ cam.points[100, 200] + T[:3, 3],
                               atol=1e-5)


@pytest.mark.parametrize(
    "depth, match",
    [
        (np.ones((4, 5, 1)), "2-D image"),
        (np.ones((3, 5)), r"does not match intrinsics 4x5"),
        (np.array([[1.0, -1.0, 1, 1, 1]] * 4), "negative values"),
        (np.array([[1.0, np.inf, 1, 1, 1]] * 4), "infinite"),
        (np.array([["a"] * 5] * 4), "numeric"),
    ],
)
def test_from_depth_rejects_bad_images(depth, match):
    K = Intrinsics(fx=100.0, fy=100.0, cx=2.0, cy=1.5, width=5, height=4)
    with pytest.raises(InvalidInput, match=match):
        from_depth(depth, K)


def test_intrinsics_are_checked():
    with pytest.raises(InvalidInput, match="fx must be a positive number, got -1"):
        Intrinsics(fx=-1, fy=1, cx=0, cy=0, width=2, height=2)
    with pytest.raises(InvalidInput, match="width must be a positive integer, got 2.5"):
        Intrinsics(fx=1, fy=1, cx=0, cy=0, width=2.5, height=2)


def test_npz_round_trip(tmp_path):
    pts = grid()
    pts[0, 1] = np.nan
    colors = np.arange(60, dtype=np.uint8).reshape(4, 5, 3)
    c = PointCloud(pts, frame="base", colors=colors, labels=np.ones((4, 5), np.int16),
                   fields={"intensity": np.linspace(0, 1, 20).reshape(4, 5)})
    save_npz(tmp_path / "c.npz", c)
    back = load_cloud(tmp_path / "c.npz")
    assert back.frame == "base" and back.shape == (4, 5)
    np.testing.assert_array_equal(back.points, c.points)
    np.testing.assert_array_equal(back.colors, colors)
    np.testing.assert_array_equal(back.labels, c.labels)
    np.testing.assert_allclose(back.fields["intensity"], c.fields["intensity"])


def test_pcd_binary_compressed_keeps_every_field(tmp_path):
    from pypcd4 import Encoding
    from pypcd4 import PointCloud as Pcd

    rng = np.random.default_rng(0)
    n = 12
    xyz = rng.uniform(-1, 1, (n, 3)).astype(np.float32)
    xyz[3] = np.nan
    rgb = np.array([0x00FF8000 + i for i in range(n)], dtype=np.uint32)
    label = np.arange(n, dtype=np.uint32)
    arr = np.empty(n, dtype=[("x", "f4"), ("y", "f4"), ("z", "f4"), ("rgba", "u4"),
                             ("label", "u4")])
    arr["x"], arr["y"], arr["z"] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    arr["rgba"], arr["label"] = rgb, label
    pcd = Pcd.from_points([arr[f] for f in arr.dtype.names], arr.dtype.names,
                          [arr.dtype[f].type for f in arr.dtype.names])
    pcd.metadata.width, pcd.metadata.height = 4, 3
    path = tmp_path / "c.pcd"
    pcd.save(path, encoding=Encoding.BINARY_COMPRESSED)
    c = load_cloud(path)
    assert c.shape == (3, 4)
    assert not c.valid[0, 3] and c.valid.sum() == n - 1
    np.testing.assert_allclose(c.points.reshape(-1, 3)[0], xyz[0])
    np.testing.assert_array_equal(c.labels.reshape(-1), label)
    assert tuple(c.colors.reshape(-1, 3)[1]) == (0xFF, 0x80, 0x01)
    assert set(c.fields) == {"rgba", "label"}


def test_ply_with_colors(tmp_path):
    from plyfile import PlyData, PlyElement

    v = np.array([(0.0, 0.0, 1.0, 255, 0, 0), (1.0, 0.0, 1.0, 0, 255, 0),
                  (0.0, 1.0, 1.0, 0, 0, 255)],
                 dtype=[("x", "f4"), ("y", "f4"), ("z", "f4"), ("red", "u1"), ("green", "u1"),
                        ("blue", "u1")])
    path = tmp_path / "c.ply"
    PlyData([PlyElement.describe(v, "vertex")]).write(str(path))
    c = load_cloud(path)
    assert c.shape == (3,) and not c.organized
    np.testing.assert_array_equal(c.colors[2], [0, 0, 255])
    np.testing.assert_allclose(c.points[1], [1.0, 0.0, 1.0])


def test_load_with_pose_gives_base_frame(tmp_path):
    c = PointCloud(grid())
    save_npz(tmp_path / "c.npz", c)
    T = pose((0.0, 0.5, 0.0), (0.1, 0.2, 0.3))
    b = load_cloud(tmp_path / "c.npz", T_base_camera=T)
    assert b.frame == "base"
    np.testing.assert_allclose(b.points, c.transform(T).points, atol=1e-6)


def test_files_that_are_not_point_clouds(tmp_path):
    (tmp_path / "notes.pcd").write_text("this is not a point cloud\n")
    with pytest.raises(InvalidInput, match="notes.pcd is not a readable PCD file"):
        load_cloud(tmp_path / "notes.pcd")
    (tmp_path / "x.ply").write_bytes(b"\x00\x01garbage")
    with pytest.raises(InvalidInput, match="x.ply is not a readable PLY"):
        load_cloud(tmp_path / "x.ply")
    np.savez(tmp_path / "a.npz", depth=np.zeros(3))
    with pytest.raises(InvalidInput, match=r"no 'points' array .*'depth'"):
        load_cloud(tmp_path / "a.npz")
    with pytest.raises(InvalidInput, match="unknown point cloud format '.txt'"):
        load_cloud(tmp_path / "a.txt")
    with pytest.raises(InvalidInput, match="does not exist"):
        load_cloud(tmp_path / "missing.pcd")


def test_pose_on_a_base_frame_file_is_refused(tmp_path):
    save_npz(tmp_path / "b.npz", PointCloud(grid(), frame="base"))
    with pytest.raises(InvalidInput, match="already in the 'base' frame"):
        load_cloud(tmp_path / "b.npz", T_base_camera=np.eye(4))
