"""plan_place: upright, reachable, clear of the other objects; bad input named."""

from __future__ import annotations

import numpy as np
import pytest

from optgrasp.collision.geometry import BoxObstacle, as_box
from optgrasp.errors import InvalidInput
from optgrasp.grasp.baselines import FIXED_HAND
from optgrasp.grasp.place import (
    HeldObject,
    PlacePlan,
    PlaceRegion,
    PlaceSettings,
    PlaceStatus,
    footprint_clearance,
    plan_place,
)

JUICE = (0.095, 0.06, 0.135)
TABLE = (np.eye(4), np.array([1.0, 1.2, 0.04]))
TABLE[0][:3, 3] = (0.70, 0.0, 0.73)  # top at 0.75 m


def side_grasp(obj):
    """A side grasp of ``obj`` at its centre, approach along base +x (the thesis' hand)."""
    G = np.eye(4)
    G[:3, :3] = FIXED_HAND
    G[:3, 3] = obj.frame[:3, 3]
    return G


@pytest.fixture(scope="module")
def held(make_object):
    obj = make_object(JUICE, yaw=0.0)  # 60 mm across the fingers (base y)
    return HeldObject.from_grasp(side_grasp(obj), obj, "juice box")


def region(x=0.45, y=-0.15, size=(0.24, 0.24), z=0.75):
    return PlaceRegion((x, y, z), size)


def test_held_object_width_between_the_fingers(held):
    assert held.grip_width == pytest.approx(0.06, abs=1e-9)


def test_place_on_a_free_table_region_is_upright_reachable_and_on_the_table(robot, held):
    plan = plan_place(robot, held, None, region(), table=TABLE)
    assert plan.success, plan.reason
    assert plan.status is PlaceStatus.OK
    np.testing.assert_allclose(plan.object_pose[:3, 2], (0, 0, 1), atol=1e-9)  # upright
    bottom = plan.object_pose[2, 3] - JUICE[2] / 2
    assert 0.75 < bottom < 0.76
    np.testing.assert_allclose(robot.fk(plan.q), plan.place_pose, atol=1e-6)
    tool = plan.object_pose @ np.linalg.inv(held.T_tool_object)
    np.testing.assert_allclose(plan.place_pose[:3, 3], tool[:3, 3], atol=2e-3)
    assert plan.preplace_pose[2, 3] > plan.place_pose[2, 3] + 0.05
    assert held.grip_width < plan.release_width <= 0.10
    assert set(plan.cost_terms) >= {"joint", "limits", "clearance"}


def test_a_place_pose_on_an_occupied_spot_is_refused(robot, held):
    # a box filling the whole region: every spot is on or against it
    blocker = (np.eye(4), np.array([0.30, 0.30, 0.05]))
    blocker[0][:3, 3] = (0.45, -0.15, 0.775)
    plan = plan_place(robot, held, None, region(), obstacles=[blocker], table=TABLE)
    assert not plan.success
    assert plan.status is PlaceStatus.OCCUPIED
    assert "on or against" in plan.reason and plan.q is None


def test_nothing_is_put_above_or_against_another_object(robot, held):
    # a small box in the middle of the region: the place keeps the margin from it
    blocker = (np.eye(4), np.array([0.06, 0.06, 0.05]))
    blocker[0][:3, 3] = (0.45, -0.15, 0.775)
    settings = PlaceSettings()
    plan = plan_place(robot, held, None, region(), obstacles=[blocker], table=TABLE,
                      settings=settings)
    assert plan.success, plan.reason
    gap = footprint_clearance(plan.object_pose, held.extents, [as_box(blocker)])
    assert gap >= settings.margin
    assert plan.clearance == pytest.approx(gap)


def test_footprint_clearance_counts_a_box_high_above_as_overlapping():
    T = np.eye(4)
    above = np.eye(4)
    above[2, 3] = 1.0
    d = footprint_clearance(T, (0.1, 0.1, 0.1), [BoxObstacle(above, np.full(3, 0.1))])
    assert d < 0


def test_a_region_off_the_table_is_refused(robot, held):
    with pytest.raises(InvalidInput, match="off the table"):
        plan_place(robot, held, None, region(x=1.20), table=TABLE)
    with pytest.raises(InvalidInput, match="off the table top"):
        plan_place(robot, held, None, region(z=0.90), table=TABLE)


def test_an_unreachable_bin_gives_a_reason(robot, held):
    far = PlaceRegion((1.6, -1.0, 0.4), (0.3, 0.3), kind="bin", wall_height=0.2,
                      drop_height=0.05, name="far bin")
    plan = plan_place(robot, held, None, far)
    assert plan.status is PlaceStatus.UNREACHABLE
    assert "no arm configuration reaches" in plan.reason


def test_a_bin_releases_the_object_above_its_rim(robot, make_object):
    obj = make_object(JUICE, yaw=0.0)
    G = np.eye(4)
    G[:3, :3] = np.column_stack([(-1, 0, 0), (0, 1, 0), (0, 0, -1)])  # from above
    G[:3, 3] = obj.frame[:3, 3]
    held = HeldObject.from_grasp(G, obj)
    b = PlaceRegion((0.10, -0.45, 0.55), (0.26, 0.30), kind="bin", wall_height=0.12,
                    drop_height=0.03, name="bin")
    plan = plan_place(robot, held, None, b, q_current=(-0.9, 0.2, 0.3, 2.0, 0.0, 0.5, 0.0))
    assert plan.success, plan.reason
    assert plan.object_pose[2, 3] - JUICE[2] / 2 == pytest.approx(0.55 + 0.12 + 0.03)
    # where it lands: on the bin's floor, below the release pose
    rest = plan.rest_pose
    assert rest[2, 3] - JUICE[2] / 2 == pytest.approx(0.55)
    np.testing.assert_allclose(rest[:3, :3], plan.object_pose[:3, :3])
    np.testing.assert_allclose(rest[:2, 3], plan.object_pose[:2, 3])
    assert PlacePlan(PlaceStatus.UNREACHABLE, "", b).rest_pose is None


def test_a_held_object_wider_than_the_opening_is_refused(robot, make_object):
    wide = make_object((0.2, 0.15, 0.1), yaw=0.0)  # 150 mm across the fingers
    held = HeldObject.from_grasp(side_grasp(wide), wide)
    with pytest.raises(InvalidInput, match="wider than the gripper's opening"):
        plan_place(robot, held, None, region(), table=TABLE)


def test_an_object_larger_than_the_region_is_refused(robot, held):
    with pytest.raises(InvalidInput, match="does not fit in place region"):
        plan_place(robot, held, None, region(size=(0.05, 0.05)), table=TABLE)


@pytest.mark.parametrize("kwargs, match", [
    ({"centre": (0, 0), "size": (0.1, 0.1)}, "centre must be"),
    ({"centre": (0, 0, 0), "size": (0.1, -1)}, "size must be"),
    ({"centre": (0, 0, 0), "size": (0.1, 0.1), "kind": "shelf"}, "kind must be"),
    ({"centre": (0, 0, 0), "size": (0.1, 0.1), "drop_height": -1.0}, "drop_height"),
])
def test_bad_regions(kwargs, match):
    with pytest.raises(InvalidInput, match=match):
        PlaceRegion(**kwargs)


def test_bad_settings_and_inputs(robot, held):
    with pytest.raises(InvalidInput, match="PlaceSettings.step"):
        PlaceSettings(step=0.0)
    with pytest.raises(InvalidInput, match="PlaceSettings.yaws"):
        PlaceSettings(yaws=0)
    with pytest.raises(InvalidInput, match="region must be a PlaceRegion"):
        plan_place(robot, held, None, "bin")
    with pytest.raises(InvalidInput, match="held_object must be a HeldObject"):
        plan_place(robot, "juice", None, region())


def _count(robot, held, r, settings, most=12) -> int:
    """How many juice boxes ``r`` takes, placed in turn until one finds no place."""
    boxes = []
    while len(boxes) < most:
        plan = plan_place(robot, held, None, r, obstacles=tuple(boxes), table=TABLE,
                          settings=settings)
        if not plan.success:
            break
        boxes.append(BoxObstacle(plan.rest_pose, np.array(JUICE)))
    return len(boxes)


def test_packing_leaves_room_for_more_objects(robot, held):
    r = region(size=(0.24, 0.24))
    packed = _count(robot, held, r, PlaceSettings(soft_clearance=0.0, pack=10.0, margin=0.01))
    spread = _count(robot, held, r, PlaceSettings(soft_clearance=0.0, margin=0.01))
    assert packed > spread, (packed, spread)
    with pytest.raises(InvalidInput, match=r"PlaceSettings.pack must be a finite number >= 0"):
        PlaceSettings(pack=-1.0)
