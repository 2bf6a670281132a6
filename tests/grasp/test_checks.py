from types import SimpleNamespace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.grasp.checks import boxes_intersect, check_grasp, check_hand, segment_hits_box
from optgrasp.grasp.gripper import JUSTINA_GRIPPER

I3 = np.eye(3)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-0.2, 0.2), min_size=3, max_size=3),
       st.lists(st.floats(0.01, 0.1), min_size=6, max_size=6))
def test_axis_aligned_boxes_overlap_iff_every_interval_does(offset, halves):
    h1, h2 = np.array(halves[:3]), np.array(halves[3:])
    t = np.array(offset)
    expected = bool(np.all(np.abs(t) <= h1 + h2))
    assert boxes_intersect(np.zeros(3), I3, h1, t, I3, h2) == expected


def test_rotated_boxes_use_the_axes_of_both():
    c = np.cos(np.pi / 4)
    R = np.array([[c, -c, 0.0], [c, c, 0.0], [0.0, 0.0, 1.0]])
    h = np.array([0.1, 0.1, 0.1])
    assert boxes_intersect(np.zeros(3), I3, h, np.array([0.0, 0.0, 0.14]), R,
                           np.array([0.1, 0.1, 0.05]))
    # overlapping along the first box's x and y, separated along the second box's diagonal axis
    far = np.array([0.22, 0.22, 0.0])
    assert np.all(np.abs(far[:2]) <= h[:2] + 0.1 * np.sqrt(2))
    assert not boxes_intersect(np.zeros(3), I3, h, far, R, h)


def test_segment_against_box():
    h = np.array([0.05, 0.05, 0.05])
    assert segment_hits_box([-1, 0, 0], [1, 0, 0], np.zeros(3), I3, h)
    assert not segment_hits_box([-1, 0.06, 0], [1, 0.06, 0], np.zeros(3), I3, h)
    assert not segment_hits_box([0.2, 0, 0], [1, 0, 0], np.zeros(3), I3, h)


def _top_pose(x, y, z):
    G = np.eye(4)
    G[:3, :3] = np.column_stack([[-1, 0, 0], [0, 1, 0], [0, 0, -1]])
    G[:3, 3] = [x, y, z]
    return G


def test_check_hand_flags_each_failure(make_box_pose):
    box_pose = make_box_pose
    size = (0.06, 0.06, 0.10)
    T = box_pose(0.4, -0.2, 0.0, size[2])
    top = T[2, 3] + size[2] / 2
    good = _top_pose(0.4, -0.2, top - 0.03)
    pre = good.copy()
    pre[2, 3] += 0.10
    assert check_hand(good, pre, T, size, JUSTINA_GRIPPER) == []
    deep = _top_pose(0.4, -0.2, top - 0.09)          # palm inside the box
    assert "palm_clear" in check_hand(deep, pre, T, size, JUSTINA_GRIPPER)
    wide = (0.06, 0.12, 0.10)                           # wider than the open fingers
    assert "fingers_clear" in check_hand(good, pre, box_pose(0.4, -0.2, 0.0, 0.1), wide,
                                         JUSTINA_GRIPPER)
    low = _top_pose(0.4, -0.2, 0.755)                   # fingertips below the table top
    assert "above_table" in check_hand(low, pre, T, size, JUSTINA_GRIPPER)
    beside = _top_pose(0.6, -0.2, top - 0.03)
    assert "contact" in check_hand(beside, pre, T, size, JUSTINA_GRIPPER)
    # a "pre-grasp" at the grasp itself puts the open fingers around the box: no collision
    # for a box that fits, but a pre-grasp inside a wider box collides
    inside = _top_pose(0.4, -0.2, top - 0.05)
    assert "pregrasp_clear" in check_hand(good, inside, box_pose(0.4, -0.2, 0.0, 0.1), wide,
                                          JUSTINA_GRIPPER)


def test_check_grasp_needs_a_plan_and_consistent_kinematics(robot, make_box_pose):
    box_pose = make_box_pose
    T = box_pose(0.4, -0.2, 0.0, 0.1)
    failed = SimpleNamespace(success=False, grasp_pose=None)
    assert check_grasp(robot, failed, T, (0.06, 0.06, 0.1), JUSTINA_GRIPPER).failed == ("planned",)
    q = np.zeros(robot.nq)
    wrong = SimpleNamespace(success=True, grasp_pose=_top_pose(0.4, -0.2, 0.82),
                            pregrasp_pose=_top_pose(0.4, -0.2, 0.92), q=q, q_pregrasp=q,
                            q_lift=q + 5.0)
    res = check_grasp(robot, wrong, T, (0.06, 0.06, 0.1), JUSTINA_GRIPPER)
    assert not res.ok and "fk" in res.failed and "limits" in res.failed


def test_check_grasp_flags_an_arm_below_the_table(robot, make_box_pose):
    T = make_box_pose(0.4, -0.2, 0.0, 0.1)
    q = np.zeros(robot.nq)  # hanging: the hand 0.47 m above the floor, the table at 0.75 m
    G = robot.fk(q)
    hanging = SimpleNamespace(success=True, grasp_pose=G, pregrasp_pose=G, q=q, q_pregrasp=q,
                              q_lift=q)
    assert "arm_above_table" in check_grasp(robot, hanging, T, (0.06, 0.06, 0.1),
                                            JUSTINA_GRIPPER).failed
    low_table = check_grasp(robot, hanging, T, (0.06, 0.06, 0.1), JUSTINA_GRIPPER,
                            table_offset=-0.2)
    assert "arm_above_table" not in low_table.failed
