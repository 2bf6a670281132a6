"""The MuJoCo clutter scene: objects, stacks, the bin, the arm's contacts, widths."""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from optgrasp.clear import JUSTINA_BIN  # noqa: E402
from optgrasp.errors import InvalidInput  # noqa: E402
from optgrasp.ik.solve import solve_ik  # noqa: E402
from optgrasp.robot import load_robot  # noqa: E402
from optgrasp.sim.clear_trial import (  # noqa: E402
    CLEAR_STRATEGIES,
    CLUTTER_REGION,
    draw_scene,
    strategy_options,
)
from optgrasp.sim.clutter import ClutterObject, WatchedArm, build_clutter  # noqa: E402
from optgrasp.sim.scene import finger_angle, reset  # noqa: E402
from optgrasp.sim.trial import Q_REST  # noqa: E402

ROBOT = load_robot()


def scene(objects):
    clutter = build_clutter(ROBOT, objects, bin_region=JUSTINA_BIN)
    reset(clutter.sim, Q_REST)
    clutter.place_all()
    return clutter


def test_objects_stand_where_asked_and_a_stack_stays_stacked():
    c = scene([ClutterObject("book", 0.42, -0.25, 0.2),
               ClutterObject("juice box", 0.42, -0.25, 0.2, on=0),
               ClutterObject("milk drink", 0.40, -0.42)])
    start = c.poses()
    arm = WatchedArm(c)
    arm.wait(1.0)
    now = c.poses()
    np.testing.assert_allclose(now[:, :3, 3], start[:, :3, 3], atol=0.005)
    top_of_book = now[0, 2, 3] + 0.5 * 0.03
    assert now[1, 2, 3] - 0.5 * 0.135 == pytest.approx(top_of_book, abs=0.003)
    assert not c.in_bin().any() and not arm.touched  # the arm at rest touches nothing


def test_an_object_in_the_bin_is_counted_there():
    c = scene([ClutterObject("milk drink", 0.40, -0.42)])
    d = c.sim.data
    a = c.qpos[0]
    d.qpos[a:a + 3] = (JUSTINA_BIN.centre[0], JUSTINA_BIN.centre[1], 0.60 + 0.046)
    mujoco.mj_forward(c.sim.model, d)
    before = c.start_poses()
    WatchedArm(c).wait(0.5)
    assert c.in_bin().tolist() == [True]
    # at given poses: where it stood at the start, it was not
    assert c.in_bin(before).tolist() == [False] and c.in_bin(c.poses()).tolist() == [True]


def test_the_watched_arm_records_what_it_touches():
    c = scene([ClutterObject("milk drink", 0.40, -0.30)])
    T = np.eye(4)  # the hand from above, its fingertips into the table top
    T[:3, :3] = np.column_stack([(-1, 0, 0), (0, 1, 0), (0, 0, -1)])
    T[:3, 3] = (0.45, -0.15, 0.76)
    res = solve_ik(ROBOT, T)
    assert res.success
    arm = WatchedArm(c)
    arm.round = 3
    c.sim.set_arm(res.q)
    arm.wait(0.2)
    assert 0 in arm.touched.get(3, set())  # the world (table)


def test_the_released_width_reaches_the_simulated_fingers():
    c = scene([ClutterObject("milk drink", 0.40, -0.30)])
    arm = WatchedArm(c)
    arm.open_gripper(width=0.05)
    target = arm.sim.data.ctrl[arm.sim.finger_act]
    np.testing.assert_allclose(target, finger_angle(0.05))
    with pytest.raises(InvalidInput, match=r"width must be a gripper width in \[0, 0.1\] m"):
        arm.open_gripper(width=0.3)


def test_scenes_have_touching_pairs_stacks_and_the_floor():
    rng = np.random.default_rng(1)
    specs = [draw_scene(i, rng) for i in range(6)]
    for s in specs:
        assert 3 <= len(s.objects) <= 6
        a, b = s.objects[:2]  # end to end along their x axes, 1 mm apart
        assert a.yaw == b.yaw
        along = np.array([np.cos(a.yaw), np.sin(a.yaw)])
        np.testing.assert_allclose(np.array([b.x - a.x, b.y - a.y]),
                                   (0.5 * (a.size[0] + b.size[0]) + 0.001) * along)
        (x0, x1), (y0, y1) = CLUTTER_REGION
        for o in s.objects:  # within the region the arm reaches
            assert x0 - 1e-9 <= o.x <= x1 + 1e-9 and y0 - 1e-9 <= o.y <= y1 + 1e-9
    assert [s.stack for s in specs] == [True, False, False, True, False, False]
    assert [s.floor for s in specs] == [True, False] * 3
    assert all(any(o.on is not None for o in s.objects) for s in specs if s.stack)


def test_bad_input():
    with pytest.raises(InvalidInput, match="unknown catalogue object 'vase'"):
        ClutterObject("vase", 0.4, -0.2)
    with pytest.raises(InvalidInput, match=r"objects\[0\].on must name an earlier object"):
        build_clutter(ROBOT, [ClutterObject("book", 0.4, -0.2, on=0)])
    with pytest.raises(InvalidInput, match="at least one object"):
        build_clutter(ROBOT, [])
    with pytest.raises(InvalidInput, match="strategy must be one of"):
        strategy_options("greedy")
    assert set(CLEAR_STRATEGIES) == {"clutter", "blind", "thesis"}


def test_the_watched_arm_records_how_high_each_object_rose_in_a_round():
    c = scene([ClutterObject("milk drink", 0.40, -0.30), ClutterObject("book", 0.42, -0.45)])
    arm = WatchedArm(c)
    arm.round = 1
    arm.wait(0.05)
    d = c.sim.data
    a = c.qpos[0]
    d.qpos[a + 2] += 0.10  # the milk drink held up, then let fall back onto the table
    d.qvel[c.dofs[0]:c.dofs[0] + 6] = 0.0
    arm.wait(0.6)
    assert arm.rise[1][0] > 0.09 and arm.rise[1][1] < 0.005
    # back where it stood: its net shift is small, it is still the one that rose
    np.testing.assert_allclose(c.poses()[0, :3, 3], c.start_poses()[0, :3, 3], atol=0.01)


def test_an_object_put_back_where_it_stood_is_graded_as_the_one_taken():
    """The target is the object that rose highest in the round: one put back where it stood
    moved less than a neighbour nudged by 1 cm, and the fingers' contact with it is not a
    contact with a non-target."""
    from types import SimpleNamespace

    from optgrasp.clear import ClearOutcome
    from optgrasp.sim.clear_trial import _grade_round

    before = np.tile(np.eye(4), (3, 1, 1))
    before[:, 0, 3] = (0.30, 0.40, 0.50)
    after = before.copy()
    after[0, 1, 3] += 0.003  # put back 3 mm off
    after[1, 1, 3] += 0.010  # nudged 1 cm: not disturbed (MOVED is 2 cm)
    clutter = SimpleNamespace(bodies=np.array([30, 31, 32]),
                              in_bin=lambda poses: np.zeros(len(poses), bool))
    obj = SimpleNamespace(pick=SimpleNamespace(executions=("ran",)),
                          outcome=ClearOutcome.NO_PLACE, reason="put back", placed=False,
                          evidence=())
    graded = _grade_round(before, after, {30}, clutter, obj, np.array([0.10, 0.0, 0.0]))
    assert graded["target"] == 0 and graded["contacts"] == 0 and graded["disturbed"] == 0
    # by the net shift alone the nudged neighbour would pass for the target
    assert _grade_round(before, after, {30}, clutter, obj)["target"] == 1
    assert _grade_round(before, after, {30}, clutter, obj)["touched"] == [30]
    # nothing rose 2 cm (the arm pushed without lifting): the net shift decides
    assert _grade_round(before, after, {30}, clutter, obj, np.full(3, 0.001))["target"] == 1
