import math

import numpy as np
import pytest

from optgrasp.errors import InvalidInput
from optgrasp.grasp.planner import plan_grasp
from optgrasp.grasp.target import grasp_target
from optgrasp.perception import make_scene, perceive
from optgrasp.perception.synthetic import place


@pytest.fixture(scope="module")
def scenes():
    """The same juice box perceived from a base-frame and from a camera-frame cloud."""
    objs = [place("juice box", 0.37, -0.2, 0.4)]
    base = make_scene(objs, rng=3)
    cam = make_scene(objs, rng=3, frame="camera")
    return base, perceive(base.cloud), perceive(cam.cloud), cam.camera_pose


def test_perceived_object_in_the_base_frame(scenes):
    syn, scene, _, _ = scenes
    t = grasp_target(scene.objects[0], scene)
    assert t.table_normal[2] > 0.99 and t.centre_height == pytest.approx(0.135 / 2, abs=0.01)
    np.testing.assert_allclose(t.frame[:3, 3], syn.poses[0][:3, 3], atol=0.01)


def test_camera_frame_scene_needs_the_camera_pose(robot, scenes):
    _, base_scene, cam_scene, T = scenes
    obj = cam_scene.objects[0]
    with pytest.raises(InvalidInput, match=r"the scene is in the camera frame: pass camera_pose"):
        plan_grasp(robot, obj, cam_scene)
    with pytest.raises(InvalidInput, match=r"object frame z axis .* is not up"):
        plan_grasp(robot, obj)
    with pytest.raises(InvalidInput, match=r"already in the base frame; camera_pose must be None"):
        plan_grasp(robot, base_scene.objects[0], base_scene, camera_pose=T)
    t_cam = grasp_target(obj, cam_scene, camera_pose=T)
    t_base = grasp_target(base_scene.objects[0], base_scene)
    np.testing.assert_allclose(t_cam.frame[:3, 3], t_base.frame[:3, 3], atol=0.005)
    assert t_cam.table_offset == pytest.approx(t_base.table_offset, abs=0.005)
    plan = plan_grasp(robot, obj, cam_scene, camera_pose=T)
    assert plan.success
    np.testing.assert_allclose(robot.fk(plan.q), plan.grasp_pose, atol=1e-12)
    assert np.linalg.norm(plan.grasp_pose[:3, 3] - t_base.frame[:3, 3]) < 0.12


def _like(obj, **changes):
    from types import SimpleNamespace
    d = {k: getattr(obj, k) for k in ("frame", "extents", "points", "shape", "radius", "centroid")}
    d.update(changes)
    return SimpleNamespace(**d)


def test_bad_objects_are_named(robot, scenes):
    _, scene, _, _ = scenes
    obj = scene.objects[0]
    with pytest.raises(InvalidInput, match=r"too few points: 5 \(need at least 20\)"):
        plan_grasp(robot, _like(obj, points=obj.points[:5]), scene)
    with pytest.raises(InvalidInput, match=r"extents must be three positive lengths"):
        plan_grasp(robot, _like(obj, extents=np.array([0.1, 0.0, 0.1])), scene)
    bad = obj.frame.copy()
    bad[0, 3] = math.nan
    with pytest.raises(InvalidInput, match=r"object frame contains NaN"):
        plan_grasp(robot, _like(obj, frame=bad), scene)
    skew = obj.frame.copy()
    skew[:3, :3] *= 2.0
    with pytest.raises(InvalidInput, match=r"object frame rotation is not orthonormal"):
        plan_grasp(robot, _like(obj, frame=skew), scene)
    with pytest.raises(InvalidInput, match=r"object shape must be 'box' or 'cylinder', got 'cone'"):
        plan_grasp(robot, _like(obj, shape="cone"), scene)
    with pytest.raises(InvalidInput, match=r"object must have .frame"):
        plan_grasp(robot, object(), scene)


def test_width_sigma_follows_the_kinect_noise_model():
    from optgrasp.grasp.target import (
        DEFAULT_CAMERA_DISTANCE,
        WIDTH_SIGMA_PER_DEPTH_SIGMA,
        kinect_depth_sigma,
        width_sigma,
    )

    # Nguyen et al. 2012: 1.2 mm + 1.9 mm (z - 0.4)^2
    assert kinect_depth_sigma(0.4) == pytest.approx(0.0012)
    assert kinect_depth_sigma(1.4) == pytest.approx(0.0012 + 0.0019)
    assert kinect_depth_sigma(0.2) == kinect_depth_sigma(0.4)
    assert width_sigma(None) == pytest.approx(WIDTH_SIGMA_PER_DEPTH_SIGMA
                                              * kinect_depth_sigma(DEFAULT_CAMERA_DISTANCE))
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(InvalidInput, match=r"camera distance must be a finite length > 0 m"):
            kinect_depth_sigma(bad)


def test_target_width_sigma_comes_from_the_camera_distance(scenes):
    from optgrasp.grasp.target import width_sigma

    syn, scene, cam_scene, T = scenes
    obj = scene.objects[0]
    unknown = grasp_target(obj, scene)
    assert unknown.camera_distance is None and unknown.width_sigma == width_sigma(None)
    seen = grasp_target(obj, scene, camera_position=T[:3, 3])
    d = float(np.linalg.norm(np.asarray(obj.centroid) - T[:3, 3]))
    assert seen.camera_distance == pytest.approx(d) and seen.width_sigma == width_sigma(d)
    # the same object in the camera frame: its distance from the optical centre
    cam = grasp_target(cam_scene.objects[0], cam_scene, T)
    assert cam.camera_distance == pytest.approx(d, abs=0.01)
    with pytest.raises(InvalidInput, match=r"camera_position must be 3 finite coordinates"):
        grasp_target(obj, scene, camera_position=[0.0, 1.0])
    with pytest.raises(InvalidInput, match=r"not both"):
        grasp_target(cam_scene.objects[0], cam_scene, T, camera_position=T[:3, 3])
