"""The cloud, the table patch and the objects in the viewer."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.errors import InvalidInput
from optgrasp.perception.cloud import PointCloud
from optgrasp.viz.perception import PATCH_THICKNESS, subsample
from optgrasp.viz.scene import OPTICAL_TO_VIEW, SceneView

ROOT = "/meshcat/optgrasp"


def decode_points(view: SceneView, path: str):
    obj = view.recorder.decoded(path)["object"]["object"]
    attrs = obj["geometries"][0]["data"]["attributes"]
    pos = np.frombuffer(attrs["position"]["array"].data, dtype=np.float32).reshape(-1, 3)
    col = np.frombuffer(attrs["color"]["array"].data, dtype=np.uint8).reshape(-1, 3)
    assert attrs["color"]["normalized"] is True
    return pos, col


def transform(view: SceneView, path: str) -> np.ndarray:
    return np.array(view.recorder.decoded(path)["transform"]["matrix"]).reshape(4, 4).T


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 5000), st.integers(1, 3000))
def test_subsample_is_even_and_bounded(n, m):
    idx = subsample(n, m)
    assert idx.size == min(n, m)
    assert np.all(np.diff(idx) > 0)
    if idx.size:
        assert idx[0] == 0
    if idx.size >= 2:
        assert idx[-1] == n - 1


@settings(max_examples=20, deadline=None)
@given(st.integers(1, 400), st.integers(0, 2**31 - 1))
def test_cloud_points_keep_their_colours(max_points, seed):
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-1, 1, (30, 20, 3)).astype(np.float32)
    pts[rng.random((30, 20)) < 0.3] = np.nan
    colors = rng.integers(0, 256, (30, 20, 3), dtype=np.uint8)
    cloud = PointCloud(points=pts, frame="base", colors=colors)
    view = SceneView()
    view.add_cloud(cloud, max_points=max_points)
    pos, col = decode_points(view, f"{ROOT}/cloud")
    valid = np.isfinite(pts).all(axis=-1)
    assert pos.shape[0] == min(max_points, int(valid.sum())) == view.n_points
    flat_p, flat_c = pts[valid], colors[valid]
    for p, c in zip(pos[:20], col[:20], strict=True):
        k = np.flatnonzero(np.all(flat_p == p, axis=1))
        assert k.size == 1 and np.array_equal(flat_c[k[0]], c)


def test_camera_cloud_needs_its_pose_next_to_a_robot(robot):
    cloud = PointCloud(points=np.ones((4, 3), dtype=np.float32), frame="camera")
    view = SceneView()
    view.add_robot(robot)
    with pytest.raises(InvalidInput, match="cloud is in the camera frame: pass T_base_camera"):
        view.add_cloud(cloud)
    T = robot.camera_pose(0.0, 0.85)
    view.add_cloud(cloud, T_base_camera=T)
    pos, _ = decode_points(view, f"{ROOT}/cloud")
    np.testing.assert_allclose(pos[0], T[:3, :3] @ np.ones(3) + T[:3, 3], atol=1e-5)


def test_camera_cloud_alone_is_shown_z_up():
    cloud = PointCloud(points=np.array([[0.0, 1.0, 2.0]], dtype=np.float32), frame="camera")
    view = SceneView()
    view.add_cloud(cloud)
    pos, col = decode_points(view, f"{ROOT}/cloud")
    # 2 m forward, 1 m down in the optical frame: x = 2, z = -1
    np.testing.assert_allclose(pos[0], [2.0, 0.0, -1.0])
    np.testing.assert_allclose(OPTICAL_TO_VIEW[:3, :3] @ [0, 1.0, 2.0], pos[0])
    assert col.shape == (1, 3)


def test_bad_max_points():
    cloud = PointCloud(points=np.ones((4, 3), dtype=np.float32), frame="base")
    with pytest.raises(InvalidInput, match="max_points must be an integer >= 1, got 0"):
        SceneView().add_cloud(cloud, max_points=0)


def test_table_patch_lies_on_the_plane_and_covers_the_inliers(synthetic, perceived):
    view = SceneView()
    view.add_scene(perceived, synthetic.cloud)
    F = transform(view, f"{ROOT}/table")
    plane = perceived.plane
    n = plane.normal / np.linalg.norm(plane.normal)
    np.testing.assert_allclose(F[:3, 2], n, atol=1e-9)
    top = F[:3, 3] + n * PATCH_THICKNESS / 2
    assert abs(n @ top + plane.offset / np.linalg.norm(plane.normal)) < 1e-6
    geo = view.recorder.decoded(f"{ROOT}/table")["object"]["object"]["geometries"][0]
    half = np.array([geo["width"], geo["height"]]) / 2
    inl = synthetic.cloud.flat[plane.inliers.reshape(-1)]
    inl = inl[np.isfinite(inl).all(axis=1)]
    local = (inl - F[:3, 3]) @ F[:3, :3]
    assert np.all(np.abs(local[:, :2]) <= half + 1e-4)
    # the synthetic table is 0.75 m high
    assert abs(top[2] - synthetic.table.height) < 0.01


def test_plane_without_cloud_is_a_patch_below_the_objects(perceived):
    view = SceneView()
    view.add_scene(perceived)
    F = transform(view, f"{ROOT}/table")
    mid = np.mean([o.frame[:3, 3] for o in perceived.objects], axis=0)
    n = perceived.plane.normal / np.linalg.norm(perceived.plane.normal)
    d = perceived.plane.offset / np.linalg.norm(perceived.plane.normal)
    below = mid - (n @ mid + d) * n  # the objects' centre projected on the plane
    np.testing.assert_allclose(F[:3, 3] + n * PATCH_THICKNESS / 2, below, atol=1e-9)
    # the objects' own points are drawn instead of the cloud
    pos, _ = decode_points(view, f"{ROOT}/objects/00/points")
    assert pos.shape[0] == min(5000, perceived.objects[0].points.shape[0])


def test_objects_boxes_follow_their_frames(perceived):
    view = SceneView()
    view.add_scene(perceived)
    for i, obj in enumerate(perceived.objects):
        path = f"{ROOT}/objects/{i:02d}"
        F = transform(view, f"{path}/frame")
        np.testing.assert_allclose(F, obj.frame, atol=1e-6)
        assert view.recorder.decoded(f"{path}/shape")["object"] is not None


@dataclass(frozen=True, eq=False)
class _Plane:
    normal: np.ndarray
    offset: float
    inliers: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class _Scene:
    plane: object
    objects: tuple
    frame: str = "base"


def test_object_with_nan_frame_is_named(perceived):
    F = perceived.objects[0].frame.copy()
    F[1, 3] = np.nan
    bad = replace(perceived.objects[0], frame=F)
    scene = _Scene(perceived.plane, (perceived.objects[1], bad))
    with pytest.raises(InvalidInput, match=r"scene\.objects\[1\]\.frame contains NaN or inf"):
        SceneView().add_scene(scene)


def test_object_with_bad_extents_is_named(perceived):
    bad = replace(perceived.objects[0], extents=np.array([0.1, -0.2, 0.3]))
    with pytest.raises(InvalidInput, match=r"scene\.objects\[0\]\.extents must be non-negative"):
        SceneView().add_scene(_Scene(None, (bad,)))


def test_object_with_a_shear_frame_is_named(perceived):
    F = perceived.objects[0].frame.copy()
    F[0, 1] += 0.5
    bad = replace(perceived.objects[0], frame=F)
    with pytest.raises(InvalidInput,
                       match=r"scene\.objects\[0\]\.frame rotation is not orthonormal"):
        SceneView().add_scene(_Scene(None, (bad,)))


def test_bad_planes_are_named():
    with pytest.raises(InvalidInput, match=r"scene\.plane\.normal contains NaN"):
        SceneView().add_scene(_Scene(_Plane(np.array([0, np.nan, 1.0]), -0.75), ()))
    with pytest.raises(InvalidInput, match=r"scene\.plane\.normal is the zero vector"):
        SceneView().add_scene(_Scene(_Plane(np.zeros(3), -0.75), ()))
    with pytest.raises(InvalidInput, match=r"scene\.plane\.offset contains NaN"):
        SceneView().add_scene(_Scene(_Plane(np.array([0, 0, 1.0]), np.nan), ()))


def test_inliers_must_match_the_cloud(synthetic):
    plane = _Plane(np.array([0, 0, 1.0]), -0.75, np.ones(7, dtype=bool))
    with pytest.raises(InvalidInput, match="inliers has 7 entries but the cloud has 307200"):
        SceneView().add_scene(_Scene(plane, ()), synthetic.cloud)


def test_scene_and_cloud_frames_must_agree(synthetic, perceived):
    cam = PointCloud(points=synthetic.cloud.points, frame="camera")
    with pytest.raises(InvalidInput, match="cloud.frame 'camera' differs from scene.frame 'base'"):
        SceneView().add_scene(perceived, cam, T_base_camera=np.eye(4))


def test_unknown_frame_name():
    with pytest.raises(InvalidInput, match="scene.frame must be 'base' or 'camera', got 'world'"):
        SceneView().add_scene(_Scene(None, (), frame="world"))


def test_camera_frame_scene_next_to_the_robot(robot):
    from optgrasp.perception import perceive
    from optgrasp.perception.synthetic import make_scene, place

    syn = make_scene([place("juice box", 0.5, -0.15)], frame="camera", rng=1)
    scene = perceive(syn.cloud)
    assert scene.frame == "camera"
    view = SceneView()
    view.add_robot(robot)
    with pytest.raises(InvalidInput, match="scene is in the camera frame: pass T_base_camera"):
        view.add_scene(scene, syn.cloud)
    view.add_scene(scene, syn.cloud, T_base_camera=syn.camera_pose)
    F = transform(view, f"{ROOT}/objects/00/frame")
    np.testing.assert_allclose(F, syn.camera_pose @ scene.objects[0].frame, atol=1e-9)
    # in the base frame the box stands where it was placed, on the 0.75 m table
    assert np.hypot(F[0, 3] - 0.5, F[1, 3] + 0.15) < 0.03
    table = transform(view, f"{ROOT}/table")
    assert abs(table[2, 3] + PATCH_THICKNESS / 2 - 0.75) < 0.01
    assert table[2, 2] > 0.99
