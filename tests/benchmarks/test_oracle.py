"""The grasp benchmark's independent oracle (benchmarks/oracle.py): hand geometry, URDF
primitives, search and checks."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("coal")
pytest.importorskip("pytracik")

_PATH = Path(__file__).resolve().parents[2] / "benchmarks" / "oracle.py"
_SPEC = importlib.util.spec_from_file_location("grasp_oracle", _PATH)
oracle = sys.modules.setdefault("grasp_oracle", importlib.util.module_from_spec(_SPEC))
_SPEC.loader.exec_module(oracle)

TABLE_Z = 0.75


def box_pose(x, y, yaw, height):
    c, s = math.cos(yaw), math.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = [x, y, TABLE_Z + height / 2]
    return T


@pytest.fixture(scope="module")
def referee(robot):
    return oracle.Oracle(robot)


@pytest.fixture(scope="module")
def milk(referee):
    size = (0.065, 0.065, 0.09)
    T = box_pose(0.38, -0.22, 0.0, size[2])
    return T, size, referee.search(T, size, "cylinder", TABLE_Z)


def _inner_faces(box, P, side):
    """y of the inner face (towards y = 0) at the finger's root and tip, wrist frame."""
    h = np.asarray(box.halfSide)
    ends = []
    for z in (-h[2], h[2]):
        ends.append((P[:3, :3] @ [0.0, -side * h[1], z] + P[:3, 3])[1])
    return ends


def test_open_fingers_taper_from_78_mm_at_the_pivots_to_100_mm_at_the_tips():
    (b1, P1), (b2, P2) = oracle.open_fingers()
    root1, tip1 = _inner_faces(b1, P1, 1.0)
    root2, tip2 = _inner_faces(b2, P2, -1.0)
    assert root1 - root2 == pytest.approx(0.078, abs=2e-4)
    assert tip1 - tip2 == pytest.approx(0.100, abs=2e-4)
    tip_z = (P1[:3, :3] @ [0.0, 0.0, b1.halfSide[2]] + P1[:3, 3])[2]
    assert tip_z == pytest.approx(0.085 + 0.09, abs=1e-3)


def test_urdf_primitives_are_read_and_other_geometry_is_named(robot):
    shapes = oracle.urdf_collision_shapes(robot.urdf.read_text(), oracle.ARM_LINKS)
    wrist = [s for link, s, _ in shapes if link == oracle.WRIST]
    assert len(wrist) == 4 and all(s.getNodeType().name == "GEOM_BOX" for s in wrist)
    mesh = ('<robot name="r"><link name="a"><collision><geometry><mesh filename="m.stl"/>'
            '</geometry></collision></link></robot>')
    with pytest.raises(ValueError, match=r"link a: collision geometry 'mesh'"):
        oracle.urdf_collision_shapes(mesh, ("a",))


def test_a_standing_milk_drink_has_a_grasp_that_passes_the_checks(referee, milk):
    T, size, res = milk
    assert res.found and res.ik_calls >= 1
    q, q_pre, q_lift = res.q
    obj = oracle.object_shape(T, size, "cylinder")
    assert referee.check_configurations(q, q_pre, q_lift, obj, TABLE_Z) == []
    W = referee.robot.frame_pose(oracle.WRIST, q)
    # the object's axis passes between the fingers, inside their span along the approach
    along = (T[:3, 3] - W[:3, 3]) @ W[:3, :3]
    assert abs(along[1]) < 0.04 and along[2] > oracle.PIVOT_Z


def test_the_search_tries_the_same_candidates_in_the_same_order(robot, referee, milk):
    T, size, _ = milk
    again = oracle.Oracle(robot).search(T, size, "cylinder", TABLE_Z)
    # TRAC-IK's joint values vary from run to run (time-bounded, racing solvers), and with
    # them which of the first candidates passes; the sampling order does not
    assert again.found
    first = list(referee.wrist_poses(T, size, fine=True))
    assert len(first) > 100
    np.testing.assert_array_equal(first[7], list(referee.wrist_poses(T, size, fine=True))[7])


def test_a_lying_cereal_box_has_no_grasp(referee):
    size = (0.24, 0.19, 0.07)          # only its 70 mm height fits between the fingers
    res = referee.search(box_pose(0.38, -0.22, 0.3, size[2]), size, "box", TABLE_Z)
    assert not res.found and res.ik_calls == 0


def test_each_check_fails_on_its_own_fault(referee, milk):
    T, size, res = milk
    q, q_pre, q_lift = res.q
    obj = oracle.object_shape(T, size, "cylinder")
    far = T.copy()
    far[:3, 3] += [0.3, 0.3, 0.0]
    assert referee.check_configurations(q, q_pre, q_lift, oracle.object_shape(far, size,
                                        "cylinder"), TABLE_Z) == ["not_between_fingers"]
    inside = referee.robot.frame_pose(oracle.WRIST, q)        # the object in the palm
    assert "object_grasp" in referee.check_configurations(
        q, q_pre, q_lift, oracle.object_shape(inside, (0.05, 0.05, 0.05), "box"), TABLE_Z)
    failed = referee.check_configurations(q, q_pre, q_lift, obj, 1.5)    # table above the arm
    assert {"table_grasp", "table_pregrasp", "table_lift"} <= set(failed)
    bad = np.array(q, float)
    bad[0] = 3.0
    assert "limits" in referee.check_configurations(bad, q_pre, q_lift, obj, TABLE_Z)
