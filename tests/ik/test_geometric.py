import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp import dh
from optgrasp.errors import InvalidInput
from optgrasp.ik.cost import CostWeights, thesis_cost
from optgrasp.ik.geometric import GeometricIK, reach_intervals
from optgrasp.ik.justina_branches import all_branches_np, wrist_centre
from optgrasp.ik.justina_search import INFEASIBLE
from optgrasp.ik.result import IKStatus

LO, HI = np.asarray(dh.JUSTINA_ARM.lower), np.asarray(dh.JUSTINA_ARM.upper)
# Interior configurations: with several joints exactly at their limits the in-limit
# solutions can be isolated points of the q1 search (see test_one_joint_at_its_limit).
unit = st.floats(1e-3, 1.0 - 1e-3)
configs = st.tuples(*[unit] * 7).map(lambda u: LO + np.asarray(u) * (HI - LO))


@pytest.fixture(scope="module", params=["grid", "golden"])
def solver(justina, request):
    return GeometricIK(justina, search=request.param)


@pytest.fixture(scope="module")
def golden(justina):
    return GeometricIK(justina, search="golden")


@settings(max_examples=60, deadline=None)
@given(configs)
def test_branches_contain_the_configuration(q):
    T = dh.JUSTINA_ARM.fk(q)
    Q, ok = all_branches_np(T, q[:1])
    assert ok.any()
    # acos near +-1 (stretched elbow, q3 ~ 0) turns rounding into ~1e-8 rad, and next to
    # the wrist singularity (q5 ~ 0) into ~1e-6 rad
    assert np.min(np.abs(Q[:, 0] - q).max(axis=1)) < 1e-5


@settings(max_examples=60, deadline=None)
@given(configs, st.floats(-1.47, 1.47))
def test_every_existing_branch_reproduces_the_pose(q, q1):
    T = dh.JUSTINA_ARM.fk(q)
    Q, ok = all_branches_np(T, np.array([q1]))
    if ok.any():
        np.testing.assert_allclose(dh.JUSTINA_ARM.fk(Q[ok]), np.broadcast_to(T, (ok.sum(), 4, 4)),
                                   atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(configs)
def test_solution_reproduces_target_within_limits(solver, justina, in_limits, q):
    T = justina.fk(q)
    res = solver.solve(T)
    assert res.status is IKStatus.SOLVED
    assert in_limits(justina, res.q)
    # at a corner of the joint box the rounding of acos near +-1 (~1e-8 rad) is clipped
    margin = np.min(np.minimum(res.q - justina.lower, justina.upper - res.q))
    atol = 1e-9 if margin > 1e-6 else 1e-6
    np.testing.assert_allclose(justina.fk(res.q), T, atol=atol)
    assert res.position_error < atol and res.orientation_error < atol
    assert res.cost == pytest.approx(thesis_cost(res.q))


@settings(max_examples=30, deadline=None)
@given(configs)
def test_left_arm_mirrors_right(justina_left, in_limits, q):
    solver = GeometricIK(justina_left)
    T = justina_left.fk(q)
    res = solver.solve(T)
    assert res.success and in_limits(justina_left, res.q)
    margin = np.min(np.minimum(res.q - justina_left.lower, justina_left.upper - res.q))
    np.testing.assert_allclose(justina_left.fk(res.q), T, atol=1e-9 if margin > 1e-6 else 1e-6)


@pytest.mark.parametrize("joint", range(7))
@pytest.mark.parametrize("side", ["lower", "upper"])
def test_one_joint_at_its_limit(solver, justina, in_limits, joint, side):
    q = np.array([0.2, 0.4, -0.3, 1.1, 0.5, 0.3, -0.4])
    q[joint] = getattr(justina, side)[joint]
    res = solver.solve(justina.fk(q))
    assert res.success and in_limits(justina, res.q)
    np.testing.assert_allclose(justina.fk(res.q), justina.fk(q), atol=1e-9)


def test_singular_wrist_is_exact(solver, justina):
    q = np.array([0.2, 0.4, -0.3, 1.1, 0.5, 0.0, -0.4])      # q6 = 0: only q5 + q7 matters
    res = solver.solve(justina.fk(q))
    assert res.success
    np.testing.assert_allclose(justina.fk(res.q), justina.fk(q), atol=1e-9)


def test_cost_never_worse_than_a_coarser_search(justina):
    rng = np.random.default_rng(7)
    fine = GeometricIK(justina, search="grid", n_samples=96)
    coarse = GeometricIK(justina, search="grid", n_samples=8)
    for q in justina.random_q(20, rng):
        T = justina.fk(q)
        a, b = fine.solve(T), coarse.solve(T)
        if a.success and b.success:
            assert a.cost <= b.cost + 0.05


def test_weights_steer_the_choice(solver, justina):
    q = np.array([0.3, 0.5, 0.4, 1.2, -0.3, 0.6, 0.2])
    T = justina.fk(q)
    free_q1 = CostWeights(joint=(0.0, 1, 1, 1, 1, 1, 1))
    heavy_q1 = CostWeights(joint=(100.0, 1, 1, 1, 1, 1, 1))
    assert abs(solver.solve(T, weights=heavy_q1).q[0]) <= abs(solver.solve(T, weights=free_q1).q[0])


def test_far_target_is_unreachable(solver, justina):
    T = justina.fk(np.zeros(7))
    T[:3, 3] += (2.0, 0.0, 0.0)
    res = solver.solve(T)
    assert res.status is IKStatus.UNREACHABLE and res.q is None and res.iterations == 0


def test_compiled_and_numpy_branches_agree(justina):
    compiled = GeometricIK(justina, search="grid")
    plain = GeometricIK(justina, search="grid", compile=False)
    rng = np.random.default_rng(12)
    for q in justina.random_q(40, rng):
        a, b = compiled.solve(justina.fk(q)), plain.solve(justina.fk(q))
        assert a.status is b.status
        np.testing.assert_allclose(a.q, b.q, atol=1e-12)


def test_golden_search_compiled_and_virtual_machine_agree(golden, justina):
    vm = GeometricIK(justina, search="golden", compile=False)
    rng = np.random.default_rng(13)
    for q in justina.random_q(10, rng):
        a, b = golden.solve(justina.fk(q)), vm.solve(justina.fk(q))
        assert a.status is b.status
        np.testing.assert_allclose(a.q, b.q, atol=1e-12)


def test_golden_search_costs_about_what_the_grid_search_costs(golden, justina):
    grid = GeometricIK(justina, search="grid")
    rng = np.random.default_rng(14)
    gaps = []
    for q in justina.random_q(200, rng):
        a, b = golden.solve(justina.fk(q)), grid.solve(justina.fk(q))
        assert a.success and b.success
        gaps.append(a.cost - b.cost)
    gaps = np.array(gaps)
    # a finer refinement: lower on most targets, on average lower, rarely much higher
    assert np.mean(gaps) < 0.0 and np.mean(gaps < 1e-9) > 0.9 and np.mean(gaps > 0.1) < 0.02


def test_golden_search_falls_back_to_the_grid(golden, justina, unsolvable_target):
    res = golden.solve(unsolvable_target(justina))
    grid = GeometricIK(justina, search="grid").solve(unsolvable_target(justina))
    assert res.status is grid.status and res.iterations == grid.iterations


def test_seed_weight_pulls_toward_the_seed(solver, justina):
    q = np.array([0.3, 0.5, 0.4, 1.2, -0.3, 0.6, 0.2])
    res = solver.solve(justina.fk(q), seed=q, weights=CostWeights(alpha=0.0, seed_weight=1.0))
    assert res.success and np.max(np.abs(res.q - q)) < 0.05


def test_is_reachable_is_necessary(solver, justina):
    rng = np.random.default_rng(4)
    assert all(solver.is_reachable(justina.fk(q)) for q in justina.random_q(50, rng))
    far = justina.fk(np.zeros(7))
    far[:3, 3] += (0.0, 0.0, 1.5)
    assert not solver.is_reachable(far)


def test_windows_lower_the_cost(justina):
    rng = np.random.default_rng(9)
    plain = GeometricIK(justina, search="grid", windows=0)
    windowed = GeometricIK(justina, search="grid", windows=4)
    gaps = []
    for q in justina.random_q(30, rng):
        a, b = plain.solve(justina.fk(q)), windowed.solve(justina.fk(q))
        assert b.success and a.success
        gaps.append(a.cost - b.cost)
    assert min(gaps) >= -1e-12 and max(gaps) > 0.0


def test_reach_intervals_cover_the_true_q1():
    rng = np.random.default_rng(3)
    for q in rng.uniform(LO, HI, size=(200, 7)):
        w = wrist_centre(dh.JUSTINA_ARM.fk(q))
        assert any(lo - 1e-9 <= q[0] <= hi + 1e-9 for lo, hi in reach_intervals(w))


def test_no_in_limit_solution_is_a_status(solver, justina, in_limits, unsolvable_target):
    res = solver.solve(unsolvable_target(justina))
    assert res.status is not IKStatus.SOLVED
    if res.q is not None:
        assert in_limits(justina, res.q)


def test_rejects_other_robots(panda):
    with pytest.raises(InvalidInput, match="needs Justina's arm"):
        GeometricIK(panda)


@pytest.mark.parametrize("kwargs, match", [
    ({"n_samples": 2}, "n_samples"), ({"n_refine": 1.5}, "n_refine"),
    ({"refine_levels": -1}, "refine_levels"), ({"windows": -2}, "windows"),
    ({"search": "newton"}, "unknown search 'newton'"), ({"coarse": 2}, "coarse must be"),
    ({"top": 9}, r"top must be an integer in \[1, 8\]"), ({"golden": -1}, "golden must")])
def test_bad_settings(justina, kwargs, match):
    with pytest.raises(InvalidInput, match=match):
        GeometricIK(justina, **kwargs)


def test_a_dh_table_of_another_structure_is_refused_when_the_solver_is_built(robot, monkeypatch):
    from dataclasses import replace

    rows = list(dh.JUSTINA_ARM.rows)
    rows[2] = replace(rows[2], d=rows[2].d + 0.01)  # a longer upper arm than the closed form's
    monkeypatch.setattr(dh, "JUSTINA_ARM", replace(dh.JUSTINA_ARM, rows=tuple(rows)))
    with pytest.raises(InvalidInput, match="assumes Justina's DH structure"):
        GeometricIK(robot, compile=False)


def test_golden_solves_do_not_carry_a_seed_pull_over(golden, justina):
    rng = np.random.default_rng(41)
    T = justina.fk(justina.random_q(1, rng)[0])
    seed = justina.random_q(1, rng)[0]
    plain = golden.solve(T)
    pulled = golden.solve(T, seed=seed, weights=CostWeights(alpha=0.0, seed_weight=1.0))
    again = golden.solve(T, seed=seed)          # a seed, but no seed weight
    assert plain.success and pulled.success
    assert np.linalg.norm(pulled.q - seed) <= np.linalg.norm(plain.q - seed) + 1e-9
    np.testing.assert_array_equal(again.q, plain.q)


def test_search_batch_takes_a_seed_weight_per_target_and_gives_the_cost(golden, justina):
    rng = np.random.default_rng(11)
    q = rng.uniform(justina.lower, justina.upper, (300, 7))     # more than one mapped call
    T_dh = golden.to_dh_batch(justina.fk_batch(q))
    seeds = (q + rng.normal(0.0, 0.2, q.shape)).T
    w, r = golden.search_inputs(CostWeights())
    sw = np.where(np.arange(300) % 3 == 0, 0.0, 10.0)
    Q, score, length, cost = golden.search_batch(T_dh, w, r, seeds, sw, with_cost=True)
    for value in (0.0, 10.0):
        rows = np.flatnonzero(sw == value)
        ref = golden.search_batch(T_dh[rows], w, r, seeds[:, rows], value)
        for got, want in zip((Q[rows], score[rows], length[rows]), ref, strict=True):
            np.testing.assert_array_equal(got, want)
    found = (length > 0.0) & (score < INFEASIBLE)
    assert found.sum() > 250
    np.testing.assert_allclose(cost[found], np.abs(Q[found] - r) @ w, rtol=0.0, atol=1e-12)
