"""perceive(): plane + objects + features, in either frame, with either method."""

from __future__ import annotations

import numpy as np
import pytest

import optgrasp.perception as perception
from optgrasp.errors import InvalidInput
from optgrasp.perception import Scene, perceive


def test_base_frame_scene(busy_scene):
    scene = perceive(busy_scene.cloud)
    assert isinstance(scene, Scene) and scene.frame == "base"
    assert len(scene.objects) == 7
    assert scene.time_total >= scene.time_plane + scene.time_objects - 1e-9
    assert scene.settings["plane_method"] == "ransac"


def test_camera_frame_scene_matches_base_frame_scene(busy_scene):
    T = busy_scene.camera_pose
    cam = busy_scene.cloud.transform(np.linalg.inv(T), frame="camera")
    base = perceive(busy_scene.cloud)
    seen = perceive(cam)
    assert seen.frame == "camera" and len(seen.objects) == len(base.objects)
    for a, b in zip(sorted(base.objects, key=lambda o: o.size),
                    sorted(seen.objects, key=lambda o: o.size), strict=True):
        assert b.height == pytest.approx(a.height, abs=0.003)
        centre = T[:3, :3] @ b.box_centre + T[:3, 3]
        assert np.linalg.norm(centre - a.box_centre) < 0.005
        frame_in_base = T @ b.frame
        assert abs(frame_in_base[:3, 0] @ a.frame[:3, 0]) > np.cos(np.radians(2))


def test_thesis_pipeline(busy_scene):
    scene = perceive(busy_scene.cloud, plane_method="thesis", object_method="thesis",
                     plane_options={"iterations": 24, "min_inlier_fraction": 0.5})
    assert scene.plane.method == "thesis" and scene.plane.iterations == 24
    assert len(scene.objects) == 1


def test_options_are_passed_and_recorded(busy_scene):
    scene = perceive(busy_scene.cloud, plane_options={"threshold": 0.015},
                     object_options={"min_points": 5000})
    assert scene.plane.threshold == 0.015
    assert all(o.size >= 5000 for o in scene.objects)
    assert scene.settings["object_options"] == {"min_points": 5000}


def test_bad_calls(busy_scene):
    with pytest.raises(InvalidInput, match="cloud must be a PointCloud, got ndarray"):
        perceive(busy_scene.cloud.points)
    with pytest.raises(InvalidInput, match="unknown plane method 'hough'"):
        perceive(busy_scene.cloud, plane_method="hough")
    with pytest.raises(InvalidInput,
                       match=r"unknown plane option\(s\) \['bogus'\] for ransac_table"):
        perceive(busy_scene.cloud, plane_options={"bogus": 1})
    with pytest.raises(InvalidInput,
                       match=r"unknown object option\(s\) \['min_points'\] for thesis_object"):
        perceive(busy_scene.cloud, object_method="thesis", object_options={"min_points": 3})


def test_public_names():
    for name in ("PointCloud", "load_cloud", "find_table", "perceive", "Scene", "Plane",
                 "DetectedObject", "make_scene", "CATALOGUE"):
        assert hasattr(perception, name), name


def test_objects_are_ranked_by_distance_from_the_reference_or_by_volume():
    from types import SimpleNamespace

    from optgrasp.perception.scene import rank_objects

    def box(x, y, size):
        return SimpleNamespace(box_centre=np.array([x, y, 0.8]), extents=np.array(size))

    objs = [box(0.5, 0.0, (0.1, 0.1, 0.1)), box(0.3, -0.2, (0.05, 0.05, 0.1)),
            box(0.4, 0.0, (0.2, 0.1, 0.1)), box(0.3, 0.2, (0.05, 0.05, 0.1))]
    assert rank_objects(objs) == [1, 3, 2, 0]  # ties (1 and 3) keep the detection order
    assert rank_objects(objs, "nearest", reference=(0.3, -0.2, 1.2))[0] == 1
    assert rank_objects(objs, "largest") == [2, 0, 1, 3]
    assert rank_objects([], "largest") == []
    with pytest.raises(InvalidInput, match=r"one of \('nearest', 'largest'\), got 'heaviest'"):
        rank_objects(objs, "heaviest")
