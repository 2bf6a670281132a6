"""Table plane: the table-prior RANSAC and the thesis' Algorithm 1."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.errors import InvalidInput, NoTableFound
from optgrasp.perception.cloud import PointCloud
from optgrasp.perception.plane import find_table, ransac_table, thesis_ransac
from optgrasp.perception.synthetic import Table, head_camera_pose, make_scene, place


def iou(a, b):
    return (a & b).sum() / (a | b).sum()


def angle_deg(a, b):
    return float(np.degrees(np.arccos(np.clip(abs(np.dot(a, b)), -1, 1))))


def test_base_frame_table_is_found_with_few_iterations(busy_scene):
    p = find_table(busy_scene.cloud)
    assert p.frame == "base" and p.method == "ransac"
    assert angle_deg(p.normal, [0, 0, 1]) < 0.3 and p.normal[2] > 0
    assert abs(-p.offset - 0.75) < 0.002
    assert iou(p.inliers, busy_scene.labels == 1) > 0.98
    assert p.inliers.shape == busy_scene.cloud.shape and p.inlier_count == p.inliers.sum()
    assert p.iterations < 100 and p.time_s > 0


def test_same_seed_same_plane(busy_scene):
    a = find_table(busy_scene.cloud, rng=3)
    b = find_table(busy_scene.cloud, rng=3)
    assert np.array_equal(a.inliers, b.inliers) and a.iterations == b.iterations


def test_camera_frame_cloud_with_no_pose(busy_scene):
    cam = busy_scene.cloud.transform(np.linalg.inv(busy_scene.camera_pose), frame="camera")
    p = find_table(cam)
    up_cam = busy_scene.camera_pose[:3, :3].T @ [0, 0, 1]
    assert angle_deg(p.normal, up_cam) < 0.3 and p.normal @ up_cam > 0
    assert p.offset > 0  # the camera is above the table
    assert iou(p.inliers, busy_scene.labels == 1) > 0.98


def test_wall_with_more_points_than_the_table_is_not_chosen():
    T = head_camera_pose(tilt=0.35)  # looks far: a wall at x = 1.3 fills most of the image
    scene = make_scene([], Table(x_range=(0.3, 1.2)), camera_pose=T, wall_x=1.3, floor=False, rng=0)
    wall = (scene.labels == 10).sum()
    assert wall > (scene.labels == 1).sum()
    baseline = thesis_ransac(scene.cloud, iterations=200, min_inlier_fraction=0.3)
    assert angle_deg(baseline.normal, [1, 0, 0]) < 5  # the unconstrained baseline takes the wall
    ours = find_table(scene.cloud)
    assert angle_deg(ours.normal, [0, 0, 1]) < 1
    # far, noisy table and the wall strip at its height
    assert iou(ours.inliers, scene.labels == 1) > 0.9


def test_tops_of_flat_objects_are_not_the_table():
    books = [place("book", 0.5 + 0.2 * i, -0.3 + 0.25 * j, 0.0) for i in range(3) for j in range(3)]
    scene = make_scene(books, rng=0)
    p = find_table(scene.cloud)
    assert abs(-p.offset - 0.75) < 0.003


def test_height_range_selects_the_table_over_the_floor():
    scene = make_scene([], Table(x_range=(0.4, 0.7), y_range=(-0.2, 0.2)), rng=0)
    floor = scene.labels == 10
    assert floor.sum() > (scene.labels == 1).sum()
    assert abs(find_table(scene.cloud).offset) < 0.01  # with no height prior the floor wins
    p = find_table(scene.cloud, height_range=(0.4, 1.2))
    assert abs(-p.offset - 0.75) < 0.003
    assert iou(p.inliers, scene.labels == 1) > 0.95


def test_no_plane_within_the_tilt_bound():
    scene = make_scene([], Table(x_range=(5.0, 6.0)), camera_pose=head_camera_pose(tilt=0.0),
                       floor=False, wall_x=2.0, rng=0)
    with pytest.raises(NoTableFound, match="within 15 deg of up"):
        find_table(scene.cloud)


def test_height_range_with_no_plane_in_it(bare_table):
    with pytest.raises(NoTableFound, match=r"at a height in \(1.0, 1.5\)"):
        find_table(bare_table.cloud, height_range=(1.0, 1.5))


@pytest.mark.parametrize("method", ["ransac", "thesis"])
def test_all_nan_cloud(method):
    cloud = PointCloud(np.full((48, 64, 3), np.nan, np.float32))
    with pytest.raises(NoTableFound, match="only 0 valid points"):
        find_table(cloud, method=method)


def test_two_valid_points():
    pts = np.full((10, 3), np.nan, np.float32)
    pts[:2] = [[0, 0, 1], [1, 0, 1]]
    with pytest.raises(NoTableFound, match="only 2 valid points"):
        find_table(PointCloud(pts, frame="base"))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"threshold": 0.0}, "threshold must be a positive distance"),
        ({"threshold": float("nan")}, "threshold must be a positive distance"),
        ({"confidence": 1.0}, r"confidence must be in \(0, 1\)"),
        ({"max_iterations": 0}, "max_iterations must be >= 1"),
        ({"height_range": (1.0, 0.5)}, "height_range must be"),
        ({"up": (0, 0, 0)}, "up must be a finite non-zero 3-vector"),
        ({"max_tilt_deg": 120}, r"max_tilt_deg must be in \(0, 90\]"),
    ],
)
def test_bad_arguments(bare_table, kwargs, match):
    with pytest.raises(InvalidInput, match=match):
        ransac_table(bare_table.cloud, **kwargs)


def test_bad_method_and_cloud(bare_table):
    with pytest.raises(InvalidInput, match="unknown plane method 'lsq'"):
        find_table(bare_table.cloud, method="lsq")
    with pytest.raises(InvalidInput, match="cloud must be a PointCloud, got ndarray"):
        find_table(bare_table.cloud.points)


def test_thesis_baseline_finds_the_table_and_applies_the_60_percent_rule(bare_table, busy_scene):
    p = find_table(bare_table.cloud, method="thesis", iterations=30)
    assert p.method == "thesis" and p.iterations == 30 and p.threshold == 0.02
    assert angle_deg(p.normal, [0, 0, 1]) < 2
    # the busy scene's table is well under 90 % of its points: the rule rejects every model
    share = (busy_scene.labels == 1).sum() / busy_scene.cloud.valid.sum()
    assert share < 0.9
    with pytest.raises(NoTableFound, match="90% of"):
        thesis_ransac(busy_scene.cloud, iterations=20, min_inlier_fraction=0.9)


def test_thesis_keeps_the_lowest_error_model():
    # two parallel slabs: the thick one has more inliers, the thin one a lower summed error
    rng = np.random.default_rng(0)
    thin = np.c_[rng.uniform(0, 1, (3000, 2)), rng.normal(0.0, 0.001, 3000)]
    thick = np.c_[rng.uniform(0, 1, (3000, 2)), 0.5 + rng.uniform(-0.015, 0.015, 3000)]
    cloud = PointCloud(np.vstack([thin, thick]).astype(np.float32), frame="base")
    p = thesis_ransac(cloud, iterations=300, min_inlier_fraction=0.4, rng=1)
    assert abs(p.offset) < 0.003  # the thin slab, z = 0


@settings(max_examples=20, deadline=None)
@given(
    tilt=st.floats(0.0, 12.0),
    azimuth=st.floats(0.0, 2 * np.pi),
    height=st.floats(0.5, 1.0),
    outliers=st.floats(0.0, 0.4),
    seed=st.integers(0, 2**16),
)
def test_recovers_random_tilted_planes(tilt, azimuth, height, outliers, seed):
    rng = np.random.default_rng(seed)
    n = np.array([np.sin(np.radians(tilt)) * np.cos(azimuth),
                  np.sin(np.radians(tilt)) * np.sin(azimuth),
                  np.cos(np.radians(tilt))])
    e1 = np.cross(n, [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    m = 4000
    uv = rng.uniform(-0.5, 0.5, (m, 2))
    pts = height * n + uv[:, :1] * e1 + uv[:, 1:] * e2 + rng.normal(0, 0.002, (m, 1)) * n
    k = int(outliers * m)
    pts[:k] = rng.uniform([-0.5, -0.5, height + 0.05], [0.5, 0.5, height + 0.4], (k, 3))
    p = find_table(PointCloud(pts.astype(np.float32), frame="base"), rng=seed)
    assert angle_deg(p.normal, n) < 1.0
    assert abs(-p.offset - height) < 0.005
    assert p.inliers[k:].mean() > 0.99


def test_main_regions_drop_small_separate_strips():
    from optgrasp.perception.plane import main_regions

    mask = np.zeros((64, 80), bool)
    mask[20:60, 10:70] = True  # the table
    mask[2:4, 0:80] = True  # a strip of wall at the table's height
    kept = main_regions(mask.reshape(-1), mask.shape).reshape(mask.shape)
    assert kept[20:60, 10:70].all() and not kept[2:4].any()
    flat = np.ones(10, bool)
    assert main_regions(flat, (10,)) is flat  # unorganized: unchanged
