"""Objects on the table: all of them, separated, with their points' indices."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from optgrasp.errors import InvalidInput, NoTableFound
from optgrasp.perception import perceive
from optgrasp.perception.cloud import PointCloud
from optgrasp.perception.objects import detect_objects, segment_objects
from optgrasp.perception.plane import find_table, ransac_table
from optgrasp.perception.synthetic import SceneObject, make_scene, object_label, place


def best_ious(scene, objects):
    """For each ground-truth object, the best IoU of a detected object's mask."""
    out = []
    for k in range(len(scene.objects)):
        gt = scene.labels == object_label(k)
        out.append(max(((gt & o.mask(gt.shape)).sum() / (gt | o.mask(gt.shape)).sum()
                        for o in objects), default=0.0))
    return np.array(out)


def test_every_object_is_found_in_a_busy_scene(busy_scene):
    objects = perceive(busy_scene.cloud).objects
    assert len(objects) == len(busy_scene.objects) == 7
    assert (best_ious(busy_scene, objects) > 0.8).all()


def test_two_boxes_touching_at_a_corner_are_two_objects(busy_scene, corner_pair_scene):
    objects = perceive(corner_pair_scene.cloud).objects
    assert len(objects) == 2
    assert (best_ious(corner_pair_scene, objects) > 0.9).all()
    for obj, truth in zip(sorted(objects, key=lambda o: o.box_centre[1]),
                          sorted(corner_pair_scene.objects, key=lambda o: o.y), strict=True):
        assert np.linalg.norm(obj.box_centre[:2] - [truth.x, truth.y]) < 0.01


def test_they_touch(corner_pair_scene):
    a, b = corner_pair_scene.objects
    # the corner of b nearest a's corner is on it (within rendering precision)
    yaw = b.yaw
    R = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    corner_b = np.array([b.x, b.y]) + R @ [-b.size[0] / 2, -b.size[1] / 2]
    np.testing.assert_allclose(corner_b, [a.x + a.size[0] / 2, a.y + a.size[1] / 2], atol=1e-9)


def test_a_box_standing_on_another_is_separate():
    lower = place("book", 0.6, 0.0, 0.2)
    upper = SceneObject("juice box", "box", (0.095, 0.06, 0.135), 0.6, 0.02, 1.0, z=0.78)
    scene = make_scene([lower, upper], rng=5)
    objects = perceive(scene.cloud).objects
    assert len(objects) == 2
    assert (best_ious(scene, objects) > 0.8).all()
    heights = sorted(o.height for o in objects)
    assert heights[0] == pytest.approx(0.03, abs=0.005)
    assert heights[1] == pytest.approx(0.165, abs=0.005)


def test_bare_table_gives_no_objects(bare_table):
    scene = perceive(bare_table.cloud)
    assert scene.objects == ()
    assert scene.plane.inlier_count > 100_000


def test_indices_points_and_mask_agree(busy_scene):
    objects = perceive(busy_scene.cloud).objects
    seen = np.zeros(busy_scene.cloud.size, dtype=bool)
    for obj in objects:
        np.testing.assert_array_equal(obj.points, busy_scene.cloud.flat[obj.indices])
        assert obj.size == obj.points.shape[0]
        assert obj.mask(busy_scene.cloud.shape).sum() == obj.size
        assert not seen[obj.indices].any()  # no point belongs to two objects
        seen[obj.indices] = True
    assert [o.size for o in objects] == sorted((o.size for o in objects), reverse=True)


def test_objects_beyond_the_table_edge_are_ignored():
    on = place("juice box", 0.6, 0.0)
    # on the floor beside the table
    off = SceneObject("crate", "box", (0.2, 0.2, 0.3), 0.6, 0.75, 0.0, z=0.0)
    scene = make_scene([on, off], rng=6)
    objects = perceive(scene.cloud).objects
    assert len(objects) == 1
    assert best_ious(scene, objects)[0] > 0.9


def test_thesis_single_object_rule(busy_scene):
    plane = find_table(busy_scene.cloud)
    (obj,) = detect_objects(busy_scene.cloud, plane, method="thesis")
    x = busy_scene.cloud.flat[obj.indices, 0]
    assert x.max() - x.min() <= 0.5 + 1e-6
    assert not plane.inliers.reshape(-1)[obj.indices].any()
    # nearest object in x is the chocolate bar at x = 0.45: its points are in
    gt = (busy_scene.labels == object_label(5)).reshape(-1)
    assert gt[obj.indices].sum() > 0.9 * gt.sum()


def test_min_points_drops_small_clusters(busy_scene):
    plane = find_table(busy_scene.cloud)
    groups = segment_objects(busy_scene.cloud, plane, min_points=8000)
    sizes = [g.size for g in groups]
    assert sizes and min(sizes) >= 8000 and len(groups) < 7


def test_bad_arguments(busy_scene):
    plane = find_table(busy_scene.cloud)
    with pytest.raises(InvalidInput, match="unknown object method 'dbscan'"):
        detect_objects(busy_scene.cloud, plane, method="dbscan")
    with pytest.raises(InvalidInput, match="margin=0.6, max_height=0.5"):
        segment_objects(busy_scene.cloud, plane, margin=0.6)
    with pytest.raises(InvalidInput, match="cell must be a positive size"):
        segment_objects(busy_scene.cloud, plane, cell=0)
    small = PointCloud(busy_scene.cloud.points[:10])
    with pytest.raises(InvalidInput,
                       match=r"inlier mask \(480, 640\) does not match cloud \(10, 640\)"):
        segment_objects(small, plane)


def test_perceive_on_a_cloud_with_no_table_raises():
    with pytest.raises(NoTableFound, match="valid points"):
        perceive(PointCloud(np.full((20, 30, 3), np.nan, np.float32)))


@settings(max_examples=6, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(yaw_a=st.floats(0, np.pi), yaw_b=st.floats(0, np.pi), x=st.floats(0.5, 0.8),
       seed=st.integers(0, 999))
def test_two_boxes_at_random_yaws(yaw_a, yaw_b, x, seed):
    a = place("cereal box", x, -0.15, yaw_a)
    b = place("game controller", x, 0.15, yaw_b)  # 30 cm apart: no contact whatever the yaws
    scene = make_scene([a, b], rng=seed)
    objects = sorted(perceive(scene.cloud).objects, key=lambda o: o.box_centre[1])
    assert len(objects) == 2
    for obj, truth in zip(objects, (a, b), strict=True):
        d = (obj.yaw - truth.yaw) % np.pi
        assert np.degrees(min(d, np.pi - d)) < 3.0
        assert abs(obj.height - truth.size[2]) < 0.005
        assert np.linalg.norm(obj.box_centre[:2] - [truth.x, truth.y]) < 0.01


def test_a_wall_behind_the_table_is_not_an_object():
    from optgrasp.perception.synthetic import Table, head_camera_pose

    scene = make_scene([place("cereal box", 0.85, 0.0, 0.4),
                        place("chocolate bar", 0.75, 0.25, 1.0)],
                       Table(x_range=(0.3, 1.0)), camera_pose=head_camera_pose(0.0, 0.45),
                       wall_x=1.25, rng=0)
    assert (scene.labels == 10).sum() > 2 * (scene.labels == 1).sum()
    objects = perceive(scene.cloud).objects
    assert len(objects) == 2
    assert (best_ious(scene, objects) > 0.8).all()
    assert max(o.extents[0] for o in objects) < 0.25


def test_an_object_cut_in_two_by_a_nearer_one_is_rejoined():
    long_box = SceneObject("long box", "box", (0.3, 0.06, 0.04), 0.85, 0.0, np.pi / 2)
    scene = make_scene([long_box, place("juice box", 0.77, 0.0, np.pi / 2)], rng=0)
    gt = (scene.labels == object_label(0)).reshape(-1)
    split = perceive(scene.cloud, object_options={"merge_occluded": False}).objects
    assert sorted(int(gt[o.indices].sum()) > 0.3 * gt.sum() for o in split).count(True) == 2
    objects = perceive(scene.cloud).objects
    assert len(objects) == 2
    whole = max(objects, key=lambda o: gt[o.indices].sum())
    assert gt[whole.indices].sum() > 0.8 * gt.sum()
    assert whole.extents[0] == pytest.approx(0.3, abs=0.01)
    assert abs(whole.box_centre[1]) < 0.01


def test_a_stack_of_two_boxes_is_two_objects_with_their_own_heights():
    lower = SceneObject("carton", "box", (0.20, 0.14, 0.10), 0.62, -0.05, 0.3)
    upper = SceneObject("small box", "box", (0.12, 0.08, 0.07), 0.62, -0.05, 0.9, z=0.85)
    scene = make_scene([lower, upper], rng=8)
    objects = perceive(scene.cloud).objects
    assert len(objects) == 2
    assert (best_ious(scene, objects) > 0.8).all()
    low, high = sorted(objects, key=lambda o: o.bottom)
    assert low.height == pytest.approx(0.10, abs=0.008) and low.supported_by is None
    assert high.bottom == pytest.approx(0.10, abs=0.008)
    assert high.height == pytest.approx(0.07, abs=0.008)
    assert objects[high.supported_by] is low
    assert high.box_centre[2] == pytest.approx(0.85 + 0.035, abs=0.008)


def test_two_boxes_touching_side_by_side_are_two_objects():
    a = SceneObject("box a", "box", (0.12, 0.08, 0.15), 0.62, 0.0)
    b = SceneObject("box b", "box", (0.12, 0.08, 0.10), 0.62, 0.08)
    scene = make_scene([a, b], rng=9)
    objects = perceive(scene.cloud).objects
    assert len(objects) == 2
    assert (best_ious(scene, objects) > 0.8).all()
    for obj, truth in zip(sorted(objects, key=lambda o: o.box_centre[1]), (a, b), strict=True):
        assert np.linalg.norm(obj.box_centre[:2] - [truth.x, truth.y]) < 0.015
        assert obj.height == pytest.approx(truth.size[2], abs=0.008)


def test_bad_segmentation_options(busy_scene):
    plane, signed = ransac_table(busy_scene.cloud)
    with pytest.raises(InvalidInput, match="segmentation must be 'grid' or 'footprint'"):
        segment_objects(busy_scene.cloud, plane, signed, segmentation="voxels")
    with pytest.raises(InvalidInput, match="stride must be a positive integer"):
        segment_objects(busy_scene.cloud, plane, signed, stride=0)


def test_footprint_segmentation_still_works(busy_scene):
    plane, signed = ransac_table(busy_scene.cloud)
    groups = segment_objects(busy_scene.cloud, plane, signed, segmentation="footprint", stride=1)
    assert len(groups) == 7
