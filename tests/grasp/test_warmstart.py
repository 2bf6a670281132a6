import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.grasp import candidates as cand
from optgrasp.grasp.gripper import JUSTINA_GRIPPER
from optgrasp.grasp.settings import PlannerSettings
from optgrasp.grasp.target import box_target
from optgrasp.grasp.warmstart import WarmStarter, _grid, offset_poses
from optgrasp.ik.cost import CostWeights


def test_a_start_switches_branch_when_the_cheapest_grasp_ik_cannot_back_off(robot):
    # a chocolate bar near the arm: the cheapest IK of the top grasp has the elbow at its
    # lower limit, from where neither the pre-grasp nor the lift is reachable nearby
    c, s = math.cos(1.09), math.sin(1.09)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = (0.381, -0.332, 0.7605)
    target = box_target(T, (0.16, 0.06, 0.021), "box", 0.75)
    settings = PlannerSettings()
    v = next(v for v in cand.variants(target, JUSTINA_GRIPPER, families=("top",),
                                      object_margin=0.01)[0] if v.label == "top@pi")
    warm = WarmStarter(robot, settings, CostWeights())
    cheapest = warm.grasp(target, v, v.nominal)
    G = cand.grasp_pose(target, v.family, v.nominal, v.flipped)
    P, L = offset_poses(target, G, v.backoff(settings.pregrasp_distance,
                                             settings.pregrasp_clearance), settings.lift_height)
    assert cheapest.success and warm._near((P, L), cheapest.q) == [None, None]
    start = warm.complete(target, v, v.nominal, cheapest)
    assert start.complete
    np.testing.assert_allclose(robot.fk(start.q), G, atol=1e-6)
    for q in (start.q_pre, start.q_lift):
        assert np.max(np.abs(q - start.q)) <= settings.max_posture_change
    np.testing.assert_allclose(robot.fk(start.q_pre)[:3, 3], P[:3, 3], atol=1e-4)


def _cereal_box_variants():
    c, s = math.cos(0.7), math.sin(0.7)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = (0.36, -0.25, 0.87)
    target = box_target(T, (0.19, 0.07, 0.24), "box", 0.75)
    return target, cand.variants(target, JUSTINA_GRIPPER, object_margin=0.01)[0]


def test_batched_golden_starts_equal_the_single_solves(robot):
    target, vs = _cereal_box_variants()
    settings = PlannerSettings()
    warm = WarmStarter(robot, settings, CostWeights(), search="golden")
    single = warm.solver
    assert single.settings["search"] == "golden"
    poses = [cand.grasp_pose(target, v.family, v.nominal, v.flipped) for v in vs]
    got = warm.ik_many(poses)
    assert warm.calls == len(poses)
    assert any(r.success for r in got) and not all(r.success for r in got)
    for T, r in zip(poses, got, strict=True):
        ref = single.solve(T, validate=False)
        assert r.success == ref.success
        if r.success:
            np.testing.assert_allclose(r.q, ref.q, rtol=0.0, atol=1e-9)
            assert r.cost == pytest.approx(ref.cost, abs=1e-9)
    q = next(r.q for r in got if r.success)
    near = warm.ik_many(poses, np.tile(q, (len(poses), 1)))
    for T, r in zip(poses, near, strict=True):
        ref = single.solve(T, q, warm.near, validate=False)
        assert r.success == ref.success
        if r.success:
            np.testing.assert_allclose(r.q, ref.q, rtol=0.0, atol=1e-9)


def test_a_batch_of_seeded_and_unseeded_poses_equals_the_separate_batches(robot):
    target, vs = _cereal_box_variants()
    poses = np.array([cand.grasp_pose(target, v.family, v.nominal, v.flipped) for v in vs])
    alone = WarmStarter(robot, PlannerSettings(), CostWeights(), search="golden")
    q = next(r.q for r in alone.ik_many(poses) if r.success)
    seeds = np.tile(q, (len(poses), 1))
    near = alone.ik_many(poses, seeds)
    mixed = WarmStarter(robot, PlannerSettings(), CostWeights(), search="golden")
    seeded = np.arange(len(poses)) % 2 == 0
    got = mixed.ik_many(poses, seeds, seeded=seeded)
    for k, r in enumerate(got):
        ref = near[k] if seeded[k] else alone.ik_many(poses[k:k + 1])[0]
        assert r.success == ref.success
        if r.success:
            np.testing.assert_array_equal(r.q, ref.q)
            assert r.cost == ref.cost
    # the unseeded rows are remembered as unseeded solves: asking again solves nothing
    before = dict(mixed._memo)
    mixed.ik_many(poses[~seeded])
    assert mixed._memo == before


def test_a_grid_search_counts_the_poses_it_tries_against_its_budget(robot):
    target, vs = _cereal_box_variants()
    warm = WarmStarter(robot, PlannerSettings(), CostWeights(), search="golden")
    for budget in (1, 5, 17):
        warm.calls = 0
        out = warm.grid_search(target, vs, "top", [], budget=budget)
        # a found start may finish its pre-grasp and lift past the budget
        assert warm.calls <= budget + (6 if out else 0)
        assert all(st.variant.family == "top" for st in out)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-0.4, 0.4), min_size=4, max_size=4),
       st.lists(st.floats(0.0, 0.4), min_size=4, max_size=4),
       st.lists(st.sampled_from([0.0, 0.5, 1.0]), min_size=4, max_size=4))
def test_the_grid_holds_each_other_point_once_fewest_changes_first(low, span, where):
    lower = np.array(low)
    upper = lower + np.array(span)
    nominal = lower + np.array(where) * (upper - lower)
    v = SimpleNamespace(lower=lower, upper=upper, nominal=nominal)
    grid = _grid(v)
    keys = {tuple(np.round(t, 9)) for t in grid}
    assert len(keys) == len(grid)                       # every point once
    assert tuple(np.round(nominal, 9)) not in keys      # the nominal is not repeated
    assert np.all(grid >= lower - 1e-12) and np.all(grid <= upper + 1e-12)
    # yaw and tilt move before height and offset, and fewer changes before more
    changed = np.abs(grid - nominal) > 1e-9
    rank = list(zip(changed[:, 2].astype(int) + changed[:, 3].astype(int),
                    changed.sum(axis=1), strict=True))
    assert rank == sorted(rank)
    # the full product of each parameter's values: tilts 0, +-half, +-full within bounds
    values = [{round(x, 9) for x in (nominal[0], lower[0], upper[0])},
              {round(x, 9) for x in (nominal[1], 0.5 * upper[1], 0.5 * lower[1], upper[1],
                                     lower[1]) if lower[1] <= x <= upper[1]},
              {round(x, 9) for x in (nominal[2], lower[2], upper[2])},
              {round(x, 9) for x in (nominal[3], upper[3], 0.5 * (lower[3] + upper[3]),
                                     lower[3])}]
    assert len(grid) + 1 == math.prod(len(s) for s in values)
