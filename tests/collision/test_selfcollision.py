from __future__ import annotations

import importlib.util
import itertools
import xml.etree.ElementTree as ET
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.collision.selfcollision import SelfCollision, self_collision
from optgrasp.errors import InvalidInput, ModelError
from optgrasp.profile import JUSTINA_READY
from optgrasp.robot import justina_urdf, load_robot

MODELS = Path(__file__).resolve().parents[2] / "models"


@pytest.fixture(scope="module")
def sc():
    return self_collision(load_robot())


def _disabled() -> set[tuple[str, str]]:
    root = ET.parse(MODELS / "justina.srdf").getroot()
    return {tuple(sorted((e.get("link1"), e.get("link2"))))
            for e in root.iter("disable_collisions")}


class _Oracle:
    """The whole robot through pinocchio's own placements and computeDistances: every shape
    pair with a right-arm shape on one side, on different links, not disabled in the SRDF."""

    def __init__(self, robot):
        self.robot = robot
        self.model = robot.full_model
        self.geom = pin.buildGeomFromUrdf(self.model, str(justina_urdf()), pin.COLLISION)
        objs = self.geom.geometryObjects
        link = [self.model.frames[go.parentFrame].name for go in objs]
        arm = [n.startswith(("right_arm_link", "right_finger")) for n in link]
        disabled = _disabled()
        self.links = []
        for i, j in itertools.combinations(range(len(objs)), 2):
            if not (arm[i] or arm[j]) or link[i] == link[j]:
                continue
            if tuple(sorted((link[i], link[j]))) in disabled:
                continue
            if "finger" in link[i] and "finger" in link[j] and arm[i] and arm[j]:
                continue  # the fingers are locked to each other in the arm's model
            self.geom.addCollisionPair(pin.CollisionPair(i, j))
            self.links.append((link[i], link[j]))
        self.data, self.gdata = self.model.createData(), self.geom.createData()

    def full_q(self, q):
        out = pin.neutral(self.model)
        for name, v in zip(self.robot.joint_names, q, strict=True):
            out[self.model.joints[self.model.getJointId(name)].idx_q] = v
        return out

    def distances(self, q):
        pin.computeDistances(self.model, self.data, self.geom, self.gdata, self.full_q(q))
        return np.array([r.min_distance for r in self.gdata.distanceResults])

    def coal_distance(self, q, shape_a, shape_b):
        """Signed distance of two named shapes straight from coal, posed by pinocchio."""
        pin.updateGeometryPlacements(self.model, self.data, self.geom, self.gdata,
                                     self.full_q(q))
        ids = [self.geom.getGeometryId(n) for n in (shape_a, shape_b)]
        req, res = coal.DistanceRequest(), coal.DistanceResult()
        req.enable_signed_distance = True
        T = [self.gdata.oMg[i] for i in ids]
        return coal.distance(self.geom.geometryObjects[ids[0]].geometry,
                             coal.Transform3s(T[0].rotation, T[0].translation),
                             self.geom.geometryObjects[ids[1]].geometry,
                             coal.Transform3s(T[1].rotation, T[1].translation), req, res)


@pytest.fixture(scope="module")
def oracle(sc):
    return _Oracle(sc.robot)


def test_the_ready_posture_is_clear(sc):
    q = np.array(JUSTINA_READY)
    assert sc.clear(q).tolist() == [True]
    assert sc.why(q) == ""
    assert sc.distances(q).distance[0] > 0.02


def test_an_arm_through_the_torso_is_refused(sc, oracle):
    rng = np.random.default_rng(4)
    Q = sc.robot.random_q(400, rng)
    # an independent search: coal straight on link 5's servo and the torso box
    depth = np.array([oracle.coal_distance(q, "right_arm_link5_0", "torso_link_0") for q in Q])
    i = int(np.argmin(depth))
    assert depth[i] < -0.005
    r = sc.distances(Q[i])
    assert r.distance[0] <= depth[i] + 1e-9
    assert not sc.clear(Q[i])[0]
    assert " mm into " in sc.why(Q[i])
    msg = sc.why(Q[i])
    a, b = r.names(0)
    assert msg == f"{a} is {-r.distance[0] * 1e3:.1f} mm into {b}"


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=7, max_size=7))
def test_agrees_with_pinocchio_compute_distances(sc, oracle, u):
    q = sc.robot.lower + np.array(u) * (sc.robot.upper - sc.robot.lower)
    ref = oracle.distances(q)
    k = int(np.argmin(ref))
    r = sc.distances(q)
    assert r.distance[0] == pytest.approx(ref[k], abs=1e-6)
    # with a cutoff the value is exact below it and a lower bound >= the cutoff above it
    cut = sc.distances(q, cutoff=0.01).distance[0]
    if ref[k] < 0.01:
        assert cut == pytest.approx(ref[k], abs=1e-6)
    else:
        assert 0.01 <= cut <= ref[k] + 1e-9
    assert sc.clear(q, margin=0.01)[0] == (ref[k] >= 0.01)


def test_batch_equals_one_by_one(sc):
    Q = sc.robot.random_q(50, np.random.default_rng(2))
    batch = sc.distances(Q)
    one = [sc.distances(q).distance[0] for q in Q]
    np.testing.assert_allclose(batch.distance, one)


def test_given_arm_poses_give_the_same_distances(sc):
    Q = sc.robot.random_q(20, np.random.default_rng(5))
    ref = sc.distances(Q, cutoff=0.01)
    given_poses = sc.distances(Q, cutoff=0.01, arm_poses=sc.arm.poses(Q))
    np.testing.assert_array_equal(given_poses.distance, ref.distance)
    np.testing.assert_array_equal(given_poses.pair, ref.pair)
    np.testing.assert_array_equal(sc.clear(Q, 0.01, sc.arm.poses(Q)), sc.clear(Q, 0.01))


def test_arm_poses_of_the_wrong_shape_are_refused(sc):
    Q = sc.robot.random_q(3, np.random.default_rng(6))
    n = len(sc.arm.shapes)
    with pytest.raises(InvalidInput, match=rf"arm_poses must have shape \(3, {n}, 4, 4\) for 3 "
                                           rf"configurations, got \(2, {n}, 4, 4\)"):
        sc.distances(Q, arm_poses=sc.arm.poses(Q[:2]))


def test_srdf_adjacent_pairs_are_the_trees(sc):
    root = ET.parse(justina_urdf()).getroot()
    with_geometry = {ln.get("name") for ln in root.iter("link") if ln.find("collision")
                     is not None}
    parent = {j.find("child").get("link"): j.find("parent").get("link")
              for j in root.iter("joint")}
    tree = set()
    for child in with_geometry:
        p = parent.get(child)
        while p is not None and p not in with_geometry:
            p = parent.get(p)
        if p is not None:
            tree.add(tuple(sorted((p, child))))
    srdf = ET.parse(MODELS / "justina.srdf").getroot()
    adjacent = {tuple(sorted((e.get("link1"), e.get("link2"))))
                for e in srdf.iter("disable_collisions") if e.get("reason") == "Adjacent"}
    assert adjacent == tree
    reasons = {e.get("reason") for e in srdf.iter("disable_collisions")}
    assert reasons <= {"Adjacent", "Always", "Never"}
    # every pair the check tests is one the file leaves enabled
    assert not {tuple(sorted(p)) for p in sc.pairs} & _disabled()


def test_srdf_is_what_the_script_writes():
    spec = importlib.util.spec_from_file_location("make_justina_srdf",
                                                  MODELS / "make_justina_srdf.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.build() == (MODELS / "justina.srdf").read_text()


def test_without_an_srdf_only_adjacent_links_are_skipped(tmp_path):
    urdf = tmp_path / "justina.urdf"
    urdf.write_text(justina_urdf().read_text())
    robot = load_robot(urdf=urdf, base="base_link", tip="right_tool")
    plain = SelfCollision(robot)
    assert plain.srdf is None
    assert set(plain.disabled.values()) == {"Adjacent"}
    assert len(plain.pairs) > len(self_collision(load_robot()).pairs)


@pytest.mark.parametrize("Q, message", [
    (np.zeros(6), r"Q must have shape \(n, 7\) or \(7,\) for justina's 7 arm joints, "
                  r"got shape \(6,\)"),
    (np.zeros((2, 3)), r"got shape \(2, 3\)"),
    ([[0.0] * 6 + [float("nan")], [0.0] * 7], r"Q has NaN or inf in configuration\(s\) \[0\]"),
    ("abc", "Q is not a numeric array of configurations"),
])
def test_bad_configurations(sc, Q, message):
    with pytest.raises(InvalidInput, match=message):
        sc.distances(Q)


def test_bad_srdf(tmp_path):
    bad = tmp_path / "bad.srdf"
    bad.write_text('<robot><disable_collisions link1="torso_link" link2="nope"/></robot>')
    with pytest.raises(ModelError, match=r"unknown links \['nope'\]"):
        SelfCollision(load_robot(), srdf=bad)
    with pytest.raises(ModelError, match="cannot read the SRDF"):
        SelfCollision(load_robot(), srdf=tmp_path / "missing.srdf")
