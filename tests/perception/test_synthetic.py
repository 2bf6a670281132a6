"""Synthetic scenes: ray casting, the head camera, noise, ground truth."""

from __future__ import annotations

import numpy as np
import pytest

from optgrasp.errors import InvalidInput
from optgrasp.perception.synthetic import (
    CATALOGUE,
    CUP_BOTTOM,
    CUP_WALL,
    DepthNoise,
    SceneObject,
    Table,
    head_camera_pose,
    make_scene,
    object_label,
    place,
)


def test_head_camera_looks_forward_and_down():
    T0 = head_camera_pose(0.0, 0.0)
    np.testing.assert_allclose(T0[:3, 2], [1, 0, 0], atol=1e-3)  # optical z forward
    np.testing.assert_allclose(T0[:3, 1], [0, 0, -1], atol=1e-3)  # optical y down
    np.testing.assert_allclose(T0[:3, 0], [0, -1, 0], atol=1e-3)  # optical x to the right
    np.testing.assert_allclose(T0[:3, 3], [0, 0, 1.535], atol=1e-3)
    down = head_camera_pose(0.0, 0.5)
    assert down[2, 2] == pytest.approx(-np.sin(0.5), abs=2e-3)
    left = head_camera_pose(0.4, 0.0)
    assert left[1, 2] == pytest.approx(np.sin(0.4), abs=2e-3)


def test_noiseless_box_top_is_exact():
    box = SceneObject("b", "box", (0.2, 0.1, 0.15), 0.6, 0.0, 0.3)
    scene = make_scene([box], noise=None)
    pts = scene.cloud.points[scene.labels == object_label(0)]
    assert pts[:, 2].max() == pytest.approx(0.9, abs=1e-5)
    assert pts[:, 2].min() >= 0.75 - 1e-5
    # every point lies inside the box
    R = scene.poses[0][:3, :3]
    local = (pts - scene.poses[0][:3, 3]) @ R
    assert (np.abs(local) <= np.array(box.size) / 2 + 1e-5).all()
    table = scene.cloud.points[scene.labels == 1]
    np.testing.assert_allclose(table[:, 2], 0.75, atol=1e-5)


def test_noiseless_cylinder_surface():
    cyl = SceneObject("c", "cylinder", (0.08, 0.08, 0.12), 0.6, 0.1)
    scene = make_scene([cyl], noise=None)
    pts = scene.cloud.points[scene.labels == object_label(0)].astype(float)
    r = np.hypot(pts[:, 0] - 0.6, pts[:, 1] - 0.1)
    top = np.abs(pts[:, 2] - 0.87) < 1e-5
    assert top.sum() > 100 and (r[top] <= 0.04 + 1e-5).all()
    np.testing.assert_allclose(r[~top], 0.04, atol=1e-4)


def test_noiseless_cup_is_open_with_walls_and_a_floor():
    cup = SceneObject("c", "cup", (0.16, 0.16, 0.09), 0.62, 0.0)
    scene = make_scene([cup], noise=None)
    pts = scene.cloud.points[scene.labels == object_label(0)].astype(float)
    r = np.hypot(pts[:, 0] - 0.62, pts[:, 1])
    z = pts[:, 2] - 0.75
    rim = np.abs(z - 0.09) < 1e-5
    floor = np.abs(z - CUP_BOTTOM) < 1e-5
    walls = ~rim & ~floor
    assert rim.sum() > 20 and (r[rim] >= 0.08 - CUP_WALL - 1e-5).all()
    # the camera sees into it: its inner floor and the inner side of the far wall
    assert floor.sum() > 500 and (r[floor] <= 0.08 - CUP_WALL + 1e-5).all()
    inner = walls & (np.abs(r - (0.08 - CUP_WALL)) < 1e-4)
    outer = walls & (np.abs(r - 0.08) < 1e-4)
    assert inner.sum() > 500 and outer.sum() > 500 and (inner | outer)[walls].all()
    assert (pts[inner, 0] > 0.62).mean() > 0.9  # the inner wall seen is the far one
    assert (pts[outer, 0] < 0.62).mean() > 0.9


def test_noise_grows_with_depth_and_is_quantised():
    flat = make_scene([], noise=DepthNoise(quantise=False, edge_jump=1.0), rng=0)
    exact = make_scene([], noise=None)
    cam = np.linalg.inv(flat.camera_pose)
    z_noisy = (flat.cloud.flat @ cam[:3, :3].T.astype(np.float32) + cam[:3, 3])[:, 2]
    z_true = (exact.cloud.flat @ cam[:3, :3].T.astype(np.float32) + cam[:3, 3])[:, 2]
    ok = np.isfinite(z_noisy) & np.isfinite(z_true)
    err, z = (z_noisy - z_true)[ok], z_true[ok]
    near, far = (z > 0.8) & (z < 1.0), (z > 2.0) & (z < 2.3)
    for sel, zc in ((near, 0.9), (far, 2.15)):
        assert err[sel].std() == pytest.approx(0.0012 + 0.0019 * (zc - 0.4) ** 2, rel=0.15)
    quant = make_scene([], noise=DepthNoise(a=0.0, b=0.0, edge_jump=1.0))
    zq = (quant.cloud.flat @ cam[:3, :3].T.astype(np.float32) + cam[:3, 3])[:, 2]
    disparity = 525.0 * 0.075 / zq[np.isfinite(zq)]
    np.testing.assert_allclose(disparity * 8, np.round(disparity * 8), atol=2e-3)


def test_depth_edges_lose_pixels():
    scene = make_scene([place("cereal box", 0.6, 0.0)], rng=0)
    exact = make_scene([place("cereal box", 0.6, 0.0)], noise=None)
    assert (scene.labels == 0).sum() > (exact.labels == 0).sum() + 200
    assert np.array_equal(np.isnan(scene.cloud.points[..., 2]), scene.labels == 0)


def test_labels_follow_the_mosd_convention(busy_scene):
    labels = set(np.unique(busy_scene.labels).tolist())
    assert {0, 1, 10} <= labels
    assert {object_label(k) for k in range(7)} <= labels
    assert object_label(2) // 10 - 2 == 2


def test_camera_frame_output():
    base = make_scene([place("juice box", 0.6, 0.0)], rng=0)
    cam = make_scene([place("juice box", 0.6, 0.0)], rng=0, frame="camera")
    assert cam.cloud.frame == "camera"
    np.testing.assert_allclose(cam.cloud.transform(cam.camera_pose).points, base.cloud.points,
                               atol=1e-5)


def test_catalogue_has_the_seven_thesis_objects():
    assert set(CATALOGUE) == {"cereal box", "juice box", "milk drink", "game controller",
                              "chocolate bar", "book", "paper bag"}
    obj = place("book", 0.5, 0.1, 0.2)
    assert obj.size == CATALOGUE["book"].size and obj.pose(0.75)[2, 3] == pytest.approx(0.765)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: place("teapot", 0, 0), "unknown catalogue object 'teapot'"),
        (lambda: SceneObject("x", "sphere", (1, 1, 1), 0, 0),
         "'box', 'cylinder' or 'cup', got 'sphere'"),
        (lambda: SceneObject("x", "cup", (0.1, 0.12, 0.1), 0, 0), "a cup needs length == width"),
        (lambda: SceneObject("x", "cup", (0.006, 0.006, 0.1), 0, 0), "diameter over 0.008 m"),
        (lambda: SceneObject("x", "box", (1, -1, 1), 0, 0), "three positive lengths"),
        (lambda: SceneObject("x", "cylinder", (0.1, 0.2, 1), 0, 0), "length == width"),
        (lambda: make_scene([], camera_pose=np.eye(3)), "camera_pose must be a 4x4"),
        (lambda: make_scene([], frame="world"), "frame must be 'base' or 'camera'"),
        (lambda: make_scene(["box"]), "SceneObject instances, got str"),
    ],
)
def test_bad_inputs(call, match):
    with pytest.raises(InvalidInput, match=match):
        call()


def test_same_seed_same_scene():
    a = make_scene([place("juice box", 0.6, 0.0)], Table(), rng=7)
    b = make_scene([place("juice box", 0.6, 0.0)], Table(), rng=7)
    np.testing.assert_array_equal(a.cloud.points, b.cloud.points)
