from __future__ import annotations

import math
from types import SimpleNamespace

import coal
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.collision import geometry as col
from optgrasp.collision import obstacles as ob
from optgrasp.collision.geometry import arm_geometry
from optgrasp.errors import InvalidInput

SEEDS = st.integers(0, 2**32 - 1)
VOXELS = st.floats(0.004, 0.03)


def _coal_point_clearance(geometry, T, points):
    """Brute force: coal's signed distance of a shape to a tiny sphere at every point."""
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    req.enable_signed_distance = True
    dot = coal.Sphere(1e-7)
    Ts = coal.Transform3s(T[:3, :3], T[:3, 3])
    out = []
    for p in points:
        res.clear()
        out.append(coal.distance(geometry, Ts, dot, coal.Transform3s(np.eye(3), p), req, res))
    return min(out) + 1e-7


def _rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _cluster(rng, n=60):
    """Points of a random box surface patch plus scatter, about 8 cm across."""
    centre = rng.uniform([0.3, -0.3, 0.75], [0.5, 0.0, 0.9])
    return centre + rng.uniform(-0.04, 0.04, size=(n, 3)) * rng.uniform(0.2, 1.0, size=3)


@settings(max_examples=40, deadline=None)
@given(SEEDS, VOXELS)
def test_every_point_lies_in_a_ball_of_its_voxel_size(seed, voxel):
    rng = np.random.default_rng(seed)
    pts = _cluster(rng, 200)
    o = ob.voxelise(pts, voxel, "cluster")
    d = np.linalg.norm(pts[:, None] - o.centres[None], axis=2) - o.radii[None]
    assert np.all(d.min(axis=1) <= 0.0)
    assert o.error_bound <= math.sqrt(3.0) * voxel + 1e-9
    assert o.count == 200 and o.voxel == voxel
    assert np.all(o.lower <= pts.min(axis=0)) and np.all(o.upper >= pts.max(axis=0))


@settings(max_examples=30, deadline=None)
@given(SEEDS, VOXELS)
def test_box_clearance_is_conservative_and_within_the_bound(seed, voxel):
    rng = np.random.default_rng(seed)
    pts = _cluster(rng)
    obstacles = ob.Obstacles([ob.voxelise(pts, voxel, "cluster")])
    T = np.eye(4)
    T[:3, :3] = _rotation(rng)
    T[:3, 3] = pts.mean(axis=0) + rng.uniform(-0.08, 0.08, 3)
    ext = rng.uniform(0.005, 0.1, 3)
    D, J = obstacles.box_clearances(T[None], ext, horizon=math.inf)
    true = _coal_point_clearance(coal.Box(*ext), T, pts)
    assert D[0] <= true + 1e-6
    assert D[0] >= true - obstacles.error_bound - 1e-6
    assert J[0] == 0


@settings(max_examples=15, deadline=None)
@given(SEEDS, VOXELS)
def test_arm_shape_clearance_is_conservative_and_within_the_bound(robot, seed, voxel):
    rng = np.random.default_rng(seed)
    geom = arm_geometry(robot)
    q = robot.random_q(1, rng)
    poses = geom.poses(q)
    k = int(rng.integers(len(geom.shapes)))
    shape = geom.shapes[k]
    # points around the chosen shape, some of them inside it
    pts = poses[0, k, :3, 3] + rng.uniform(-1, 1, (40, 3)) * (shape.radius + 0.03)
    obstacles = ob.Obstacles([ob.voxelise(pts, voxel, "cloud")])
    D, _ = obstacles.shape_clearances(geom.shapes, poses, horizon=math.inf)
    true = _coal_point_clearance(shape.geometry, poses[0, k], pts)
    if shape.kind == "cylinder" and true < 0.0:  # see the test of every primitive kind
        assert D[0, k] <= 1e-6
        return
    assert D[0, k] <= true + 1e-6
    assert D[0, k] >= true - obstacles.error_bound - 1e-6


def test_far_pairs_get_a_lower_bound_above_the_horizon(robot):
    geom = arm_geometry(robot)
    poses = geom.poses(np.zeros((1, robot.nq)))
    far = ob.Obstacles([ob.voxelise([[5.0, 5.0, 5.0], [5.01, 5.0, 5.0]], name="far away")])
    D, J = far.shape_clearances(geom.shapes, poses)
    exact, _ = far.shape_clearances(geom.shapes, poses, horizon=math.inf)
    assert np.all(D > ob.HORIZON) and np.all(D <= exact + 1e-12)
    assert np.all(J == 0)
    assert far.clearance(geom.shapes, poses)[3] == 0
    d, i, k, j = ob.Obstacles().clearance(geom.shapes, poses)
    assert (d, i, k, j) == (math.inf, -1, -1, -1)


def test_the_nearest_of_several_obstacles_is_named(robot):
    a = ob.box_obstacle((np.eye(4), [0.02, 0.02, 0.02]), name="a")
    T = np.eye(4)
    T[:3, 3] = [0.3, 0, 0]
    b = ob.box_obstacle((T, [0.02, 0.02, 0.02]), name="b")
    obstacles = ob.Obstacles([a, b])
    F = np.tile(np.eye(4), (2, 1, 1))
    F[0, :3, 3] = [0.05, 0, 0]
    F[1, :3, 3] = [0.26, 0, 0]
    D, J = obstacles.box_clearances(F, [0.02, 0.02, 0.02])
    assert J.tolist() == [0, 1]
    np.testing.assert_allclose(D, [0.03, 0.02], atol=1e-9)  # the grid reaches the faces
    assert obstacles.name(1) == "b" and obstacles.names == ("a", "b")


def _scene(frame="base", T=None):
    """Two boxes on a table z = 0.75 (base frame), seen as a 'cloud' of their points plus
    stray points: 40 above the table away from everything, 10 next to the target and
    table points; in ``frame`` (T: base <- camera)."""
    rng = np.random.default_rng(0)
    target = rng.uniform([0.37, -0.25, 0.75], [0.43, -0.19, 0.85], (300, 3))
    other = rng.uniform([0.37, -0.10, 0.75], [0.43, -0.04, 0.80], (200, 3))
    stray = rng.uniform([0.55, -0.3, 0.80], [0.57, -0.28, 0.82], (40, 3))
    near = rng.uniform([0.435, -0.24, 0.78], [0.445, -0.20, 0.80], (10, 3))
    table = np.column_stack([rng.uniform(0.3, 0.7, 100), rng.uniform(-0.4, 0.1, 100),
                             np.full(100, 0.752)])
    pts = np.vstack([target, other, stray, near, table, [[np.nan] * 3]])
    normal, offset = np.array([0.0, 0.0, 1.0]), -0.75
    if frame == "camera":
        inv = np.linalg.inv(T)
        pts = pts @ inv[:3, :3].T + inv[:3, 3]
        normal, offset = inv[:3, :3] @ normal, offset - (inv[:3, :3] @ normal) @ inv[:3, 3]
    plane = SimpleNamespace(normal=normal, offset=offset,
                            signed_distance=lambda p: np.asarray(p) @ normal + offset)

    def obj(idx, centre, ext):
        F = np.eye(4)
        F[:3, 3] = centre
        if frame == "camera":
            F = np.linalg.inv(T) @ F
        return SimpleNamespace(indices=idx, points=pts[idx], frame=F, extents=np.array(ext))

    objects = (obj(np.arange(300), [0.40, -0.22, 0.80], [0.06, 0.06, 0.10]),
               obj(np.arange(300, 500), [0.40, -0.07, 0.775], [0.06, 0.06, 0.05]))
    cloud = SimpleNamespace(points=pts.astype(np.float32), frame=frame)
    return SimpleNamespace(plane=plane, objects=objects, frame=frame), cloud, stray


def test_scene_obstacles_are_the_other_objects_and_the_unexplained_points():
    scene, cloud, stray = _scene()
    obs = ob.scene_obstacles(scene, cloud, scene.objects[0])
    assert obs.names == ("object 1 (0.06 x 0.06 x 0.05 m)", "unexplained points (40 points)")
    unexplained = ob.unexplained_points(cloud, scene, scene.objects[0])
    np.testing.assert_allclose(np.sort(unexplained, axis=0), np.sort(stray, axis=0), atol=1e-6)
    # without a target every object is an obstacle, and the points beside it are unexplained
    obs = ob.scene_obstacles(scene, cloud)
    assert len(obs) == 3 and obs.names[2] == "unexplained points (50 points)"
    assert len(ob.scene_obstacles(scene, None, scene.objects[1])) == 1


def test_points_beside_the_table_are_not_above_it():
    # the robot's own arm beside the table, as high as the objects, is no obstacle
    scene, cloud, stray = _scene()
    rng = np.random.default_rng(1)
    body = rng.uniform([0.0, -0.25, 0.80], [0.05, -0.15, 1.10], (60, 3))
    pts = np.vstack([np.asarray(cloud.points, float), body])
    table_idx = np.arange(550, 650)  # the table points of _scene
    plane = SimpleNamespace(normal=scene.plane.normal, offset=scene.plane.offset,
                            signed_distance=scene.plane.signed_distance,
                            inliers=table_idx)
    seen = SimpleNamespace(plane=plane, objects=scene.objects, frame="base")
    with_body = SimpleNamespace(points=pts, flat=pts, frame="base")
    unexplained = ob.unexplained_points(with_body, seen, scene.objects[0])
    np.testing.assert_allclose(np.sort(unexplained, axis=0), np.sort(stray, axis=0), atol=1e-6)
    # a plane without inliers (a hand-made one) keeps every point above it
    assert len(ob.unexplained_points(SimpleNamespace(points=pts, frame="base"), scene,
                                     scene.objects[0])) == len(stray) + len(body)


def test_a_camera_frame_scene_gives_base_frame_obstacles(robot):
    T = robot.camera_pose(-0.3, 0.85)
    base, base_cloud, _ = _scene()
    cam, cam_cloud, _ = _scene("camera", T)
    a = ob.scene_obstacles(base, base_cloud, base.objects[0])
    b = ob.scene_obstacles(cam, cam_cloud, cam.objects[0], camera_pose=T)
    assert a.names == b.names
    for x, y in zip(a.items, b.items, strict=True):
        np.testing.assert_allclose(x.lower, y.lower, atol=2e-3)
        np.testing.assert_allclose(x.upper, y.upper, atol=2e-3)


@pytest.mark.parametrize("points, voxel, match", [
    ([[0.0, 0.0, np.nan]], 0.01, "1 non-finite points"),
    ([[0.0, 0.0, np.inf], [0, 0, 0]], 0.01, "non-finite"),
    ([[0.0, 0.0]], 0.01, r"\(N, 3\) array of points with N >= 1, got shape \(1, 2\)"),
    (np.zeros((0, 3)), 0.01, r"got shape \(0, 3\)"),
    ("abc", 0.01, "must be an"),
    ([[0.0, 0.0, 0.0]], 0.0, "voxel must be a finite size > 0"),
    ([[0.0, 0.0, 0.0]], -0.01, "voxel must be a finite size > 0"),
    ([[0.0, 0.0, 0.0]], math.inf, "voxel must be a finite size > 0"),
    ([[0.0, 0.0, 0.0]], True, "voxel must be a finite size > 0"),
])
def test_voxelise_rejects_bad_input(points, voxel, match):
    with pytest.raises(InvalidInput, match=match):
        ob.voxelise(points, voxel)


def test_queries_reject_bad_input(robot):
    geom = arm_geometry(robot)
    obs = ob.Obstacles([ob.voxelise([[0.4, 0.0, 0.8]])])
    poses = geom.poses(np.zeros((2, robot.nq)))
    with pytest.raises(InvalidInput, match=r"poses must be \(N, 15, 4, 4\)"):
        obs.shape_clearances(geom.shapes, poses[:, :3])
    bad = poses.copy()
    bad[0, 0, 0, 0] = np.nan
    with pytest.raises(InvalidInput, match="poses contain NaN"):
        obs.clearance(geom.shapes, bad)
    with pytest.raises(InvalidInput, match=r"frames must be a finite \(N, 4, 4\)"):
        obs.box_clearances(np.eye(4), [0.1, 0.1, 0.1])
    with pytest.raises(InvalidInput, match=r"extents must be \(3,\) or \(1, 3\) sizes > 0"):
        obs.box_clearances(np.eye(4)[None], [0.1, 0.0, 0.1])
    with pytest.raises(InvalidInput, match=r"extents must be \(3,\) or \(1, 3\)"):
        obs.box_clearances(np.eye(4)[None], [0.1, 0.1])
    with pytest.raises(InvalidInput, match="obstacles must be PointObstacle, got str"):
        ob.Obstacles(["object"])
    with pytest.raises(InvalidInput, match="obstacles must be an Obstacles"):
        ob.as_obstacles(3)
    assert len(ob.as_obstacles(None)) == 0 and len(ob.as_obstacles(obs.items[0])) == 1


def test_scene_obstacles_reject_bad_input(robot):
    scene, cloud, _ = _scene()
    with pytest.raises(InvalidInput, match="scene must be a Scene"):
        ob.scene_obstacles(object())
    with pytest.raises(InvalidInput, match="already in the base frame; camera_pose must be None"):
        ob.scene_obstacles(scene, camera_pose=np.eye(4))
    cam, cam_cloud, _ = _scene("camera", robot.camera_pose(0.0, 0.85))
    with pytest.raises(InvalidInput, match="the scene is in the camera frame: pass camera_pose"):
        ob.scene_obstacles(cam)
    with pytest.raises(InvalidInput, match="cloud frame 'camera' differs from the scene's 'base'"):
        ob.scene_obstacles(scene, cam_cloud)
    with pytest.raises(InvalidInput, match="max_height 0.01 m must exceed min_height 0.02"):
        ob.unexplained_points(cloud, scene, min_height=0.02, max_height=0.01)
    with pytest.raises(InvalidInput, match="target_pad must be a finite length >= 0"):
        ob.unexplained_points(cloud, scene, target_pad=-1.0)
    broken = SimpleNamespace(plane=scene.plane, frame="base", objects=(
        SimpleNamespace(indices=np.arange(2), points=np.array([[0, 0, np.nan]] * 2),
                        frame=np.eye(4), extents=np.ones(3)),))
    with pytest.raises(InvalidInput, match="object 0 points has 2 non-finite points"):
        ob.scene_obstacles(broken)


def _primitive(kind, rng):
    """A Shape of ``kind`` with random sizes (m) and its coal geometry."""
    r, hl = rng.uniform(0.005, 0.04), rng.uniform(0.005, 0.08)
    if kind == "sphere":
        return col.Shape("s", "l", 0, np.eye(4), kind, np.array([r, 0.0, 0.0]), r,
                         coal.Sphere(r))
    if kind == "capsule":
        return col.Shape("c", "l", 0, np.eye(4), kind, np.array([r, hl, 0.0]), r + hl,
                         coal.Capsule(r, 2 * hl))
    if kind == "cylinder":
        return col.Shape("y", "l", 0, np.eye(4), kind, np.array([r, hl, 0.0]),
                         float(np.hypot(r, hl)), coal.Cylinder(r, 2 * hl))
    h = rng.uniform(0.005, 0.05, 3)
    return col.Shape("b", "l", 0, np.eye(4), kind, h, float(np.linalg.norm(h)), coal.Box(*2 * h))


@settings(max_examples=40, deadline=None)
@given(SEEDS, VOXELS, st.sampled_from(["box", "cylinder", "capsule", "sphere"]))
def test_every_primitive_kind_is_conservative_and_within_the_bound(seed, voxel, kind):
    rng = np.random.default_rng(seed)
    shape = _primitive(kind, rng)
    T = np.eye(4)
    T[:3, :3] = _rotation(rng)
    T[:3, 3] = rng.uniform(-0.05, 0.05, 3)
    pts = rng.uniform(-1, 1, (40, 3)) * (shape.radius + 0.03)
    obstacles = ob.Obstacles([ob.voxelise(pts, voxel, "cloud")])
    D, _ = obstacles.shape_clearances((shape,), T[None, None], horizon=math.inf)
    true = _coal_point_clearance(shape.geometry, T, pts)
    if kind == "cylinder" and true < 0.0:
        # coal's penetration depth of a cylinder (EPA on a curved shape) can point the wrong
        # way (e.g. radially for a point nearer an end cap): only the overlap is compared
        assert D[0, 0] <= 1e-6
        return
    assert D[0, 0] <= true + 1e-6
    assert D[0, 0] >= true - obstacles.error_bound - 1e-6


def test_a_point_inside_a_cylinder_is_as_deep_as_its_nearest_face():
    shape = col.Shape("y", "l", 0, np.eye(4), "cylinder", np.array([0.03, 0.07, 0.0]),
                      float(np.hypot(0.03, 0.07)), coal.Cylinder(0.03, 0.14))
    obstacles = ob.Obstacles([ob.voxelise([[0.005, 0.0, -0.062]], name="dot")])
    D, _ = obstacles.shape_clearances((shape,), np.eye(4)[None, None], horizon=math.inf)
    assert D[0, 0] == pytest.approx(-0.008, abs=1e-6)  # 8 mm to the end cap, 25 mm radially
