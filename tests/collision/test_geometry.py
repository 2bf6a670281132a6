from __future__ import annotations

import coal
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.collision import geometry as col
from optgrasp.collision.geometry import arm_geometry
from optgrasp.errors import InvalidInput

from ..motion.conftest import FakeObject, FakePlane

SEEDS = st.integers(0, 2**32 - 1)


def _coal_distance(shape, T, other, T_other):
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    return coal.distance(shape.geometry, coal.Transform3s(T[:3, :3], T[:3, 3]), other,
                         T_other, req, res)


def _random_q(robot, seed, n):
    return robot.random_q(n, np.random.default_rng(seed))


def test_geometry_covers_every_moving_link_and_the_fingers(robot):
    geom = arm_geometry(robot)
    links = {s.link for s in geom.shapes}
    assert links == {f"right_arm_link{i}" for i in range(1, 8)} | {"right_finger_a",
                                                                     "right_finger_b"}
    assert {geom.shapes[k].link for k in np.flatnonzero(geom.is_finger)} == {
        "right_finger_a", "right_finger_b"}
    assert arm_geometry(robot) is geom


@settings(max_examples=15, deadline=None)
@given(SEEDS)
def test_joint_frames_match_pinocchio(robot, seed):
    geom = arm_geometry(robot)
    Q = _random_q(robot, seed, 3)
    J = geom.joint_frames(Q)
    for i, q in enumerate(Q):
        for j in range(robot.nq):
            np.testing.assert_allclose(J[i, j], robot.frame_pose(f"right_arm_link{j + 1}", q),
                                       atol=1e-12)


@settings(max_examples=15, deadline=None)
@given(SEEDS)
def test_link_frames_tool_is_the_chains_forward_kinematics(robot, seed):
    Q = _random_q(robot, seed, 5)
    lf = col.link_frames(robot)
    assert col.link_frames(robot) is lf
    np.testing.assert_allclose(lf.tool(Q), robot.chain.fk(Q), atol=1e-12)
    np.testing.assert_allclose(lf.tool(Q[:1])[0], robot.fk(Q[0]), atol=1e-12)


def test_link_frames_move_a_prismatic_joint_along_its_axis():
    from optgrasp.chain import PRISMATIC, REVOLUTE, SerialChain

    P = np.tile(np.eye(4), (3, 1, 1))
    P[1, :3, 3] = [0.0, 0.0, 0.5]
    P[2, :3, 3] = [0.2, 0.0, 0.0]
    chain = SerialChain(P, np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]), (REVOLUTE, PRISMATIC),
                        ("turn", "slide"))
    Q = np.array([[np.pi / 2, 0.3], [0.0, -0.1], [1.0, 0.0]])
    np.testing.assert_allclose(col.LinkFrames(chain).tool(Q), chain.fk(Q), atol=1e-12)
    # a quarter turn, then 0.5 m up and 0.3 m along the turned x, then the tip's 0.2 m
    np.testing.assert_allclose(col.LinkFrames(chain).tool(Q[:1])[0, :3, 3], [0.0, 0.5, 0.5],
                               atol=1e-12)


def test_finger_shape_poses_follow_the_finger_frames(robot):
    geom = arm_geometry(robot)
    q = _random_q(robot, 3, 1)[0]
    P = geom.poses(q[None])[0]
    for k, s in enumerate(geom.shapes):
        if s.link == "right_finger_a":
            finger = robot.frame_pose("right_finger_a", q)
            # the URDF puts the finger box half its 0.09 m length along the finger's z
            np.testing.assert_allclose(P[k][:3, 3], finger[:3, 3] + 0.045 * finger[:3, 2],
                                       atol=1e-12)


@settings(max_examples=20, deadline=None)
@given(SEEDS, st.floats(0.3, 1.3), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3))
def test_plane_clearance_matches_coal_halfspace(robot, seed, height, nx, ny):
    n = np.array([nx, ny, 1.0])
    n /= np.linalg.norm(n)
    plane = col.HalfSpace(n, -height)
    geom = arm_geometry(robot)
    P = geom.poses(_random_q(robot, seed, 2))
    d = col.plane_clearance(geom.shapes, P, plane)
    hs = coal.Halfspace(n, height)
    for i in range(P.shape[0]):
        for k, s in enumerate(geom.shapes):
            ref = _coal_distance(s, P[i, k], hs, coal.Transform3s())
            assert d[i, k] == pytest.approx(ref, abs=1e-6)


@settings(max_examples=20, deadline=None)
@given(SEEDS)
def test_plane_clearance_of_every_primitive_kind_matches_coal(seed):
    rng = np.random.default_rng(seed)
    r, hl, half = rng.uniform(0.005, 0.04), rng.uniform(0.005, 0.08), rng.uniform(0.005, 0.05, 3)
    shapes = (
        col.Shape("b", "l", 0, np.eye(4), "box", half, float(np.linalg.norm(half)),
                  coal.Box(*2 * half)),
        col.Shape("y", "l", 0, np.eye(4), "cylinder", np.array([r, hl, 0.0]),
                  float(np.hypot(r, hl)), coal.Cylinder(r, 2 * hl)),
        col.Shape("c", "l", 0, np.eye(4), "capsule", np.array([r, hl, 0.0]), r + hl,
                  coal.Capsule(r, 2 * hl)),
        col.Shape("s", "l", 0, np.eye(4), "sphere", np.array([r, 0.0, 0.0]), r, coal.Sphere(r)),
    )
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)
    plane = col.HalfSpace(n, float(rng.uniform(-0.1, 0.1)))
    P = np.tile(np.eye(4), (3, len(shapes), 1, 1))
    for i in range(3):
        for k in range(len(shapes)):
            A = np.linalg.qr(rng.normal(size=(3, 3)))[0]
            P[i, k, :3, :3] = A * np.sign(np.linalg.det(A))
            P[i, k, :3, 3] = rng.uniform(-0.2, 0.2, 3)
    d = col.plane_clearance(shapes, P, plane)
    hs = coal.Halfspace(n, -plane.offset)
    for i in range(3):
        for k, s in enumerate(shapes):
            ref = _coal_distance(s, P[i, k], hs, coal.Transform3s())
            assert d[i, k] == pytest.approx(ref, abs=1e-6)


@settings(max_examples=10, deadline=None)
@given(SEEDS, st.floats(0.05, 0.4), st.floats(-0.5, 0.0), st.floats(0.7, 1.1))
def test_pruned_box_clearance_equals_brute_force(robot, seed, x, y, z):
    geom = arm_geometry(robot)
    F = np.eye(4)
    F[:3, 3] = (x, y, z)
    box = col.as_box((F, (0.08, 0.05, 0.12)))
    P = geom.poses(_random_q(robot, seed, 40))
    mask = ~geom.is_finger
    d, i, k = col.clearance(box, geom.shapes, P, mask)
    other, T_other = coal.Box(0.08, 0.05, 0.12), coal.Transform3s(F[:3, :3], F[:3, 3])
    ref = min((_coal_distance(geom.shapes[kk], P[ii, kk], other, T_other), ii, kk)
              for ii in range(P.shape[0]) for kk in np.flatnonzero(mask))
    assert d == pytest.approx(ref[0], abs=1e-9)
    assert not geom.is_finger[k]
    assert _coal_distance(geom.shapes[k], P[i, k], other, T_other) == pytest.approx(d)


def test_box_point_distance_inside_and_outside():
    F = np.eye(4)
    F[:3, 3] = (1.0, 0.0, 0.0)
    box = col.as_box((F, (0.2, 0.4, 0.6)))
    pts = np.array([[1.0, 0.0, 0.0], [1.3, 0.0, 0.0], [1.2, 0.3, 0.0], [1.05, 0.0, 0.0]])
    np.testing.assert_allclose(col.box_point_distance(box, pts),
                               [-0.1, 0.2, np.hypot(0.1, 0.1), -0.05])


def test_configuration_through_the_table_is_caught(robot, scene_q):
    geom = arm_geometry(robot)
    plane = col.as_plane(FakePlane(np.array([0.0, 0.0, 1.0]), -0.75))
    hanging = np.zeros(robot.nq)  # the arm hangs down to z = 0.47 m
    d, i, k = col.clearance(plane, geom.shapes, geom.poses(hanging[None]))
    assert d < -0.2
    assert geom.shapes[k].link in ("right_arm_link7", "right_finger_a", "right_finger_b")
    d_ok, _, _ = col.clearance(plane, geom.shapes, geom.poses(scene_q["grasp"][None]))
    assert d_ok > 0.01


def test_attached_box_moves_with_the_tool(robot, scene_q, juice_box):
    geom = arm_geometry(robot)
    box = col.as_box(juice_box)
    shape = col.attached_box(geom, box, scene_q["grasp"])
    J = geom.joint_frames(np.stack([scene_q["grasp"], scene_q["lift"]]))[:, shape.joint]
    at_grasp, at_lift = J @ shape.placement
    np.testing.assert_allclose(at_grasp, box.frame, atol=1e-12)
    tool_g, tool_l = robot.fk(scene_q["grasp"]), robot.fk(scene_q["lift"])
    np.testing.assert_allclose(at_lift, tool_l @ np.linalg.inv(tool_g) @ box.frame, atol=1e-9)


def test_obstacle_forms_are_accepted(table_plane, table_box):
    assert isinstance(col.as_obstacle(table_plane), col.HalfSpace)
    assert isinstance(col.as_obstacle(((0.0, 0.0, 1.0), -0.75)), col.HalfSpace)
    assert isinstance(col.as_obstacle(table_box), col.BoxObstacle)
    assert isinstance(col.as_obstacle((table_box.frame, table_box.extents)), col.BoxObstacle)


@pytest.mark.parametrize("plane, match", [
    (((0.0, 0.0, 2.0), -0.75), "table normal must be a finite unit 3-vector"),
    (((0.0, float("nan"), 1.0), -0.75), "table normal must be a finite unit 3-vector"),
    (((0.0, 0.0, 1.0), float("inf")), "table offset must be finite, got inf"),
    ("table", "table must have .normal and .offset or be a \\(normal, offset\\) tuple, got str"),
])
def test_bad_planes(plane, match):
    with pytest.raises(InvalidInput, match=match):
        col.as_plane(plane)


def test_bad_boxes():
    skew = np.eye(4)
    skew[0, 1] = 0.5
    with pytest.raises(InvalidInput, match="target frame rotation is not orthonormal"):
        col.as_box((skew, (0.1, 0.1, 0.1)), "target")
    with pytest.raises(InvalidInput, match=r"target frame must be a 4x4 homogeneous transform, "
                                           r"got shape \(3, 3\)"):
        col.as_box((np.eye(3), (0.1, 0.1, 0.1)), "target")
    with pytest.raises(InvalidInput, match="object extents must be three sizes > 0"):
        col.as_box(FakeObject(np.eye(4), np.array([0.1, 0.0, 0.1])))
    with pytest.raises(InvalidInput, match="object must have .frame and .extents"):
        col.as_box(42)


@settings(max_examples=20, deadline=None)
@given(SEEDS)
def test_reach_bounds_the_motion_of_every_corner(robot, seed):
    geom = arm_geometry(robot)
    rng = np.random.default_rng(seed)
    q = robot.random_q(1, rng)[0]
    dq = rng.normal(size=robot.nq) * 1e-3
    P0, P1 = geom.poses(np.stack([q, q + dq]))
    signs = np.array(np.meshgrid(*[[-1.0, 1.0]] * 3)).reshape(3, -1).T
    moved = 0.0
    for k, s in enumerate(geom.shapes):
        half = s.half if s.kind == "box" else np.array([s.half[0], s.half[0], s.half[1]])
        corners = signs * half
        a = corners @ P0[k][:3, :3].T + P0[k][:3, 3]
        b = corners @ P1[k][:3, :3].T + P1[k][:3, 3]
        moved = max(moved, float(np.max(np.linalg.norm(a - b, axis=1))))
    assert moved <= np.abs(dq) @ geom.reach()
    assert np.all(np.diff(geom.reach()) <= 1e-12)  # joints nearer the base move more


def test_worst_clearance_is_relative_to_each_shapes_margin(robot):
    geom = arm_geometry(robot)
    q = np.array([-0.9, 0.2, 0.3, 2.0, 0.0, 0.5, 0.0])
    poses = geom.poses(q[None])
    plane = col.HalfSpace(np.array([0.0, 0.0, 1.0]), -0.75)
    d = col.plane_clearance(geom.shapes, poses, plane)[0]
    margins = np.where(geom.is_finger, 0.0, 10.0)  # the arm links need 10 m: they lose
    slack, dist, i, k = col.worst_clearance(plane, geom.shapes, poses, margins)
    arm = np.flatnonzero(~geom.is_finger)
    assert k == arm[np.argmin(d[arm])] and i == 0
    assert dist == pytest.approx(d[k]) and slack == pytest.approx(d[k] - 10.0)
    slack, dist, _, k = col.worst_clearance(plane, geom.shapes, poses, np.zeros(len(d)))
    assert k == int(np.argmin(d)) and slack == pytest.approx(d.min())
    assert col.worst_clearance(plane, (), poses[:, :0], np.zeros(0))[3] == -1


def test_a_grown_box_keeps_its_frame_and_refuses_a_bad_pad():
    from optgrasp.collision.geometry import BoxObstacle, grown

    F = np.eye(4)
    F[:3, 3] = (0.1, 0.2, 0.3)
    box = grown(BoxObstacle(F, np.array([0.2, 0.07, 0.03])), 0.02)
    np.testing.assert_allclose(box.extents, [0.24, 0.11, 0.07])
    np.testing.assert_allclose(box.frame, F)
    for bad in (-0.01, float("nan")):
        with pytest.raises(InvalidInput, match="pad must be a finite length >= 0"):
            grown(BoxObstacle(F, np.ones(3)), bad)
