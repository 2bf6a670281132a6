"""Multi-view fusion: registration of head views with known motion, and real consecutive frames."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from optgrasp.errors import InvalidInput
from optgrasp.perception import load_cloud, perceive
from optgrasp.perception.cloud import PointCloud
from optgrasp.perception.fusion import FusionSettings, fuse_views, pose_error
from optgrasp.perception.synthetic import head_camera_pose, make_scene, place

OBJECTS = [place("cereal box", 0.6, 0.0, 0.5), place("juice box", 0.7, 0.25, 1.0),
           place("milk drink", 0.55, -0.25), place("book", 0.85, -0.1, 0.3)]
PCL_FRAMES = sorted((Path(__file__).resolve().parents[2].parent / "shared" / "data" / "pcl")
                    .glob("frame_*.pcd"))


@pytest.fixture(scope="module")
def head_views():
    """Views from pan 0 and -0.3 rad, true poses, and guesses off by about 1 cm and 1 deg."""
    rng = np.random.default_rng(0)
    views, truth, guesses = [], [], []
    for k, pan in enumerate((0.0, -0.3)):
        T = head_camera_pose(pan, 0.85)
        views.append(make_scene(OBJECTS, camera_pose=T, rng=k, frame="camera").cloud)
        truth.append(T)
        P = np.eye(4)
        if k:
            P[:3, :3] = Rotation.from_rotvec(rng.normal(0, np.radians(1.0), 3)).as_matrix()
            P[:3, 3] = rng.normal(0, 0.01, 3)
        guesses.append(P @ T)
    return views, truth, guesses, fuse_views(views, guesses)


def test_known_motion_is_recovered(head_views):
    views, truth, guesses, fused = head_views
    t0, r0 = pose_error(guesses[1], truth[1])
    assert t0 > 0.005 and r0 > np.radians(0.5)  # the guess itself is not good enough
    t, r = pose_error(fused.poses[1], truth[1])
    assert t < 0.005 and r < np.radians(0.5)
    np.testing.assert_allclose(fused.poses[0], guesses[0])
    assert fused.residuals[1] < fused.initial_residuals[1]
    assert fused.overlaps[1] > 0.5


def test_fused_cloud_gives_the_objects(head_views):
    views, truth, _, fused = head_views
    assert fused.cloud.frame == "base" and not fused.cloud.organized
    scene = perceive(fused.cloud, plane_options={"height_range": (0.3, 1.5)})
    assert abs(-scene.plane.offset - 0.75) < 0.003
    assert len(scene.objects) == len(OBJECTS)
    for obj in scene.objects:
        truth_obj = min(OBJECTS,
                        key=lambda o: np.hypot(o.x - obj.box_centre[0], o.y - obj.box_centre[1]))
        assert np.hypot(truth_obj.x - obj.box_centre[0], truth_obj.y - obj.box_centre[1]) < 0.01
        assert abs(obj.height - truth_obj.size[2]) < 0.005


@pytest.mark.skipif(len(PCL_FRAMES) != 3,
                    reason="the three consecutive PCL frames are not in ../shared/data/pcl")
def test_three_real_frames_fuse_consistently():
    views = [load_cloud(p) for p in PCL_FRAMES]
    fused = fuse_views(views)
    for i in (1, 2):
        assert fused.residuals[i] < 0.003  # median point-to-map distance after registration
        assert fused.overlaps[i] > 0.95
        assert fused.residuals[i] < fused.initial_residuals[i]
        t, r = pose_error(fused.poses[i], np.eye(4))
        assert t < 0.05 and r < np.radians(5)  # a small hand-held motion


def test_bad_inputs(head_views):
    views, truth, guesses, _ = head_views
    with pytest.raises(InvalidInput, match="at least one view"):
        fuse_views([])
    with pytest.raises(InvalidInput, match="view 0 must be in the camera frame, got 'base'"):
        fuse_views([views[0].transform(truth[0])])
    with pytest.raises(InvalidInput, match="view 1 must be a PointCloud, got ndarray"):
        fuse_views([views[0], views[1].points])
    with pytest.raises(InvalidInput, match="1 initial poses for 2 views"):
        fuse_views(views, guesses[:1])
    with pytest.raises(InvalidInput, match=r"initial_poses\[1\] must be a 4x4"):
        fuse_views(views, [np.eye(4), np.eye(3)])
    empty = PointCloud(np.full((10, 10, 3), np.nan, np.float32))
    with pytest.raises(InvalidInput, match="view 0 has only 0 valid points in range"):
        fuse_views([empty])
    with pytest.raises(InvalidInput, match="min_range < max_range"):
        FusionSettings(min_range=3.0, max_range=1.0)
    with pytest.raises(InvalidInput, match="sigmas must be positive"):
        FusionSettings(sigmas=())
