import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import optgrasp as og
from optgrasp import dh
from optgrasp.errors import InvalidInput
from optgrasp.ik import solve_ik
from optgrasp.ik.batch import IKBatchResult, fk_batch, solve_ik_batch
from optgrasp.ik.cost import CostWeights
from optgrasp.ik.mapped import chunk_size
from optgrasp.ik.result import IKStatus
from optgrasp.poses import pose_errors

LO, HI = np.asarray(dh.JUSTINA_ARM.lower), np.asarray(dh.JUSTINA_ARM.upper)
unit = st.floats(1e-3, 1.0 - 1e-3)
configs = st.tuples(*[unit] * 7).map(lambda u: LO + np.asarray(u) * (HI - LO))


def _far(robot):
    T = robot.fk(robot.mid)
    T[:3, 3] += (0.0, 0.0, 2.0)
    return T


def _same_as_single(robot, targets, method, seeds=None, weights=None, **kw):
    batch = solve_ik_batch(robot, targets, method, seeds, weights, **kw)
    singles = [solve_ik(robot, T, method, None if seeds is None else seeds[i], weights)
               for i, T in enumerate(targets)]
    assert len(batch) == len(singles)
    for i, res in enumerate(singles):
        assert batch.status[i] is res.status, i
        if res.q is None:
            assert np.isnan(batch.q[i]).all() and batch.position_error[i] == np.inf
        else:
            np.testing.assert_allclose(batch.q[i], res.q, atol=1e-9)
            assert batch.cost[i] == pytest.approx(res.cost, abs=1e-9)
            assert batch.position_error[i] == pytest.approx(res.position_error, abs=1e-9)
            assert batch.orientation_error[i] == pytest.approx(res.orientation_error, abs=1e-9)
    return batch, singles


@settings(max_examples=15, deadline=None)
@given(st.lists(configs, min_size=1, max_size=6))
def test_geometric_batch_is_the_single_solve(justina, qs):
    targets = np.array([justina.fk(q) for q in qs] + [_far(justina)])
    batch, _ = _same_as_single(justina, targets, "geometric")
    assert batch.success[:-1].all() and batch.status[-1] is IKStatus.UNREACHABLE
    assert batch.detail[-1] == "wrist centre out of reach"


def test_geometric_batch_with_seeds_and_threads(justina):
    rng = np.random.default_rng(21)
    Q = justina.random_q(40, rng)
    targets = justina.fk_batch(Q)
    seeds = justina.random_q(40, rng)
    w = CostWeights(seed_weight=0.3)
    for threads in (1, 2):
        batch, _ = _same_as_single(justina, targets, "geometric", seeds, w, threads=threads)
        assert batch.success.all()


def test_left_arm_batch(justina_left):
    rng = np.random.default_rng(22)
    _same_as_single(justina_left, justina_left.fk_batch(justina_left.random_q(20, rng)),
                    "geometric")


def test_auto_batch_falls_back_like_the_single_solve(justina, unsolvable_target):
    rng = np.random.default_rng(23)
    targets = np.concatenate([justina.fk_batch(justina.random_q(10, rng)),
                              [unsolvable_target(justina), _far(justina)]])
    batch, _ = _same_as_single(justina, targets, "auto")
    assert batch.success[:10].all() and batch.status[-1] is IKStatus.UNREACHABLE


def test_nlp_batch_matches_the_single_solve(panda):
    rng = np.random.default_rng(24)
    targets = np.concatenate([panda.fk_batch(panda.random_q(40, rng)), [_far(panda)]])
    seeds = panda.random_q(41, rng)
    for s in (None, seeds):
        batch = solve_ik_batch(panda, targets, "nlp", s)
        singles = [solve_ik(panda, T, "nlp", None if s is None else s[i])
                   for i, T in enumerate(targets)]
        assert list(batch.success) == [r.success for r in singles]
        assert batch.status[-1] is IKStatus.UNREACHABLE
        for i in np.flatnonzero(batch.success):
            pe, oe = pose_errors(panda.fk(batch.q[i]), targets[i])
            assert pe <= 1e-4 and oe <= 1e-3
            assert np.all(batch.q[i] >= panda.lower) and np.all(batch.q[i] <= panda.upper)


def test_nlp_batch_on_justina_is_the_single_solve(justina):
    rng = np.random.default_rng(25)
    _same_as_single(justina, justina.fk_batch(justina.random_q(15, rng)), "nlp")


def test_qp_batch_is_the_single_solve(justina):
    rng = np.random.default_rng(26)
    _same_as_single(justina, justina.fk_batch(justina.random_q(4, rng)), "qp")


def test_empty_batch(justina):
    batch = solve_ik_batch(justina, np.zeros((0, 4, 4)))
    assert isinstance(batch, IKBatchResult) and len(batch) == 0 and batch.q.shape == (0, 7)


def test_exported_from_the_package():
    assert og.solve_ik_batch is solve_ik_batch and og.fk_batch is fk_batch


def test_chunk_sizes():
    assert [chunk_size(n) for n in (0, 1, 2, 5, 17, 64, 65, 10_000)] == \
        [1, 1, 4, 16, 64, 64, 256, 256]


def _bad(kind):
    T = np.tile(np.eye(4), (3, 1, 1))
    if kind == "nan":
        T[2, 0, 3] = np.nan
    elif kind == "row":
        T[1, 3, 0] = 0.5
    elif kind == "ortho":
        T[0, 0, 0] = 1.1
    elif kind == "mirror":
        T[1, :3, :3] = np.diag([1.0, 1.0, -1.0])
    return T


@pytest.mark.parametrize("targets, match", [
    (np.eye(4), r"targets must have shape \(N, 4, 4\), got shape \(4, 4\)"),
    (np.zeros((2, 3, 4)), r"must have shape \(N, 4, 4\), got shape \(2, 3, 4\)"),
    ([["a"]], "targets is not a numeric array"),
    (_bad("nan"), r"targets\[2\] contains NaN or inf"),
    (_bad("row"), r"targets\[1\] last row must be \[0, 0, 0, 1\]"),
    (_bad("ortho"), r"targets\[0\] rotation is not orthonormal"),
    (_bad("mirror"), r"targets\[1\] rotation is a reflection")])
def test_bad_targets(justina, targets, match):
    with pytest.raises(InvalidInput, match=match):
        solve_ik_batch(justina, targets)


def test_bad_arguments(justina):
    T = np.tile(justina.fk(justina.mid), (2, 1, 1))
    with pytest.raises(InvalidInput, match=r"seeds must have shape \(7,\) or \(2, 7\)"):
        solve_ik_batch(justina, T, seeds=np.zeros((3, 7)))
    with pytest.raises(InvalidInput, match=r"seeds\[1\] must be finite and within the joint"):
        solve_ik_batch(justina, T, seeds=np.array([justina.mid, justina.upper + 0.1]))
    with pytest.raises(InvalidInput, match=r"seeds\[0\] must be finite"):
        solve_ik_batch(justina, T, seeds=np.full(7, np.nan))
    with pytest.raises(InvalidInput, match="unknown IK method 'fast'"):
        solve_ik_batch(justina, T, method="fast")
    with pytest.raises(InvalidInput, match="weights must be a CostWeights, got dict"):
        solve_ik_batch(justina, T, weights={})
    with pytest.raises(InvalidInput, match="threads must be an integer >= 1, got 0"):
        solve_ik_batch(justina, T, threads=0)


def test_one_seed_for_all(justina):
    T = np.tile(justina.fk(justina.mid), (3, 1, 1))
    batch = solve_ik_batch(justina, T, seeds=justina.mid)
    assert batch.success.all()


@settings(max_examples=20, deadline=None)
@given(st.lists(configs, min_size=1, max_size=8))
def test_fk_batch_is_fk(justina, qs):
    Q = np.array(qs)
    T = fk_batch(justina, Q)
    for q, Ti in zip(Q, T, strict=True):
        np.testing.assert_allclose(Ti, justina.fk(q), atol=1e-12)


def test_fk_batch_bad_input(justina):
    with pytest.raises(InvalidInput, match=r"configurations must have shape \(N, 7\)"):
        fk_batch(justina, np.zeros(7))
    Q = np.zeros((3, 7))
    Q[1, 4] = np.inf
    with pytest.raises(InvalidInput, match=r"configurations\[1\] contains NaN or inf"):
        fk_batch(justina, Q)
    with pytest.raises(InvalidInput, match="configurations are not numeric"):
        fk_batch(justina, [["x"] * 7])
