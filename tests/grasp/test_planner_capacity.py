"""Objects near the gripper's capacity: the clearance floor from the width's uncertainty."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from optgrasp.grasp import candidates as cand
from optgrasp.grasp.gripper import JUSTINA_GRIPPER
from optgrasp.grasp.planner import plan_for_target
from optgrasp.grasp.settings import GraspWeights, PlannerSettings
from optgrasp.grasp.target import box_target

G = JUSTINA_GRIPPER
TIGHT = PlannerSettings(position_tolerance=1e-4)


def _box(make_box_pose, size, x=0.38, y=-0.2, yaw=0.3, distance=0.8):
    return box_target(make_box_pose(x, y, yaw, size[2]), size, table_height=0.75,
                      camera_distance=distance)


def _free_per_side(plan, target) -> float:
    """Least free clearance (m) on either side of the true box at the plan's hand pose: the
    fingers' gap where the box reaches deepest into them, against the box's corners."""
    T = np.linalg.inv(plan.grasp_pose) @ target.frame
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    pts = (signs * target.extents / 2) @ T[:3, :3].T + T[:3, 3]     # tool frame
    half_gap = G.side_clearance(0.0, float(-pts[:, 2].min()))       # gap/2 there
    return min(half_gap - float(pts[:, 1].max()), half_gap + float(pts[:, 1].min()))


def test_a_box_85_mm_across_gets_a_grasp_with_the_floor_free(robot, make_box_pose):
    t = _box(make_box_pose, (0.15, 0.085, 0.045))
    floor = G.side_floor(t.width_sigma)
    plan = plan_for_target(robot, t, GraspWeights(), G, None, TIGHT)
    assert plan.success, plan.reasons
    assert _free_per_side(plan, t) >= floor - 1e-4
    assert 0.085 + 2 * floor <= G.max_opening


def test_a_box_98_mm_across_is_rejected_naming_width_opening_and_floor(robot, make_box_pose):
    t = _box(make_box_pose, (0.15, 0.098, 0.045))
    floor = G.side_floor(t.width_sigma)
    plan = plan_for_target(robot, t, GraspWeights(), G, None, TIGHT)
    assert not plan.success
    msg = (f"too wide: 98.0 mm across the fingers > the 100 mm opening minus "
           f"{floor * 1e3:.1f} mm clearance floor per side")
    assert all(msg in why for why in plan.reasons.values())


def test_the_floor_grows_with_the_camera_distance(make_box_pose):
    floors = [G.side_floor(_box(make_box_pose, (0.15, 0.085, 0.045), distance=d).width_sigma)
              for d in (0.5, 0.8, 1.0, 1.5, 2.5)]
    assert floors[0] == G.finger_clearance               # close by: the mechanical floor
    assert all(b >= a for a, b in zip(floors, floors[1:], strict=False))
    assert floors[-1] > floors[2] > floors[0]
    # far enough away, an 85 mm box no longer fits
    far = _box(make_box_pose, (0.15, 0.085, 0.045), distance=3.0)
    _, rejected = cand.variants(far, G, families=("top",))
    assert any("too wide: 85.0 mm" in r.reason for r in rejected)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(0.05, 0.093), st.floats(0.02, 0.06), st.floats(-math.pi, math.pi),
       st.floats(0.5, 1.3), st.floats(0.32, 0.44), st.floats(-0.3, -0.12))
def test_the_chosen_free_clearance_is_never_below_the_floor(robot, make_box_pose, width,
                                                            height, yaw, distance, x, y):
    t = _box(make_box_pose, (0.15, width, height), x, y, yaw, distance)
    plan = plan_for_target(robot, t, GraspWeights(), G, None, TIGHT)
    floor = G.side_floor(t.width_sigma)
    if plan.success:
        assert _free_per_side(plan, t) >= floor - 1e-4
    else:
        assert width + 2 * floor > G.max_opening or all(plan.reasons.values())


def test_clearance_term_counts_only_near_the_floor(make_box_pose):
    t = _box(make_box_pose, (0.15, 0.085, 0.045))
    v = [v for v in cand.variants(t, G, families=("top",))[0] if v.label == "top@0"][0]
    c0, slope, k = v.clearance
    assert k == 3 and slope > 0                           # higher grasp point: more room
    # the model gives the gripper's clearance where the box's top face sits
    h = 0.005
    depth = t.extents[2] / 2 - h
    assert c0 + slope * h == pytest.approx(G.side_clearance(0.085, depth), abs=1e-12)
