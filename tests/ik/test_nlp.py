
import casadi as ca
import numpy as np
import pytest

from optgrasp.errors import InvalidInput
from optgrasp.ik.compiled import cache_dir, compiled
from optgrasp.ik.cost import CostWeights
from optgrasp.ik.nlp import NlpIK
from optgrasp.ik.reach import ReachSphere
from optgrasp.ik.result import IKStatus


@pytest.fixture(scope="module")
def panda_nlp(panda):
    return NlpIK(panda, compile=False, restarts=40)


def test_solves_random_panda_targets(panda, panda_nlp, in_limits):
    rng = np.random.default_rng(11)
    solved = 0
    for q in panda.random_q(30, rng):
        res = panda_nlp.solve(panda.fk(q), seed=panda.mid)
        if res.success:
            solved += 1
            assert in_limits(panda, res.q)
            assert res.position_error <= 1e-4 and res.orientation_error <= 1e-3
    assert solved >= 28


def test_is_deterministic(panda, panda_nlp):
    T = panda.fk(panda.random_q(1, np.random.default_rng(5))[0])
    a, b = panda_nlp.solve(T), panda_nlp.solve(T)
    np.testing.assert_array_equal(a.q, b.q)


def test_justina_starts_from_the_closed_form(justina, in_limits):
    nlp = NlpIK(justina, compile=False)
    q = np.array([0.3, 0.5, 0.4, 1.2, -0.3, 0.6, 0.2])
    res = nlp.solve(justina.fk(q))
    assert res.success and in_limits(justina, res.q)
    from optgrasp.ik.geometric import GeometricIK
    assert res.cost <= GeometricIK(justina).solve(justina.fk(q)).cost + 1e-12


def test_tighter_tolerances_are_met(panda):
    nlp = NlpIK(panda, compile=False, position_tolerance=1e-6, orientation_tolerance=1e-5)
    T = panda.fk(np.array([0.3, 0.2, -0.1, -1.5, 0.2, 1.6, 0.4]))
    res = nlp.solve(T, seed=panda.mid)
    assert res.success and res.position_error <= 1e-6 and res.orientation_error <= 1e-5


def test_seed_weight_pulls_toward_the_seed(panda):
    nlp = NlpIK(panda, compile=False, polish_calls=4)
    q_true = np.array([0.3, 0.2, -0.1, -1.5, 0.2, 1.6, 0.4])
    T = panda.fk(q_true)
    near = nlp.solve(T, seed=q_true, weights=CostWeights(alpha=0.0, seed_weight=1.0))
    assert near.success and np.max(np.abs(near.q - q_true)) < 1e-3


def test_far_target_rejected_before_iterating(panda, panda_nlp):
    T = np.eye(4)
    T[:3, 3] = (3.0, 0.0, 0.5)
    res = panda_nlp.solve(T)
    assert res.status is IKStatus.UNREACHABLE and res.iterations == 0 and res.q is None


def test_unsolvable_justina_target_is_a_status(justina, unsolvable_target, in_limits):
    res = NlpIK(justina, compile=False, restarts=3).solve(unsolvable_target(justina))
    assert res.status is not IKStatus.SOLVED
    if res.q is not None:
        assert in_limits(justina, res.q)


@pytest.mark.parametrize("kwargs, match", [
    (dict(backend="snopt"), "unknown NLP backend 'snopt'"),
    (dict(inner=0), "inner"), (dict(restarts=-1), "restarts"), (dict(mu=0.0), "mu")])
def test_bad_settings(panda, kwargs, match):
    with pytest.raises(InvalidInput, match=match):
        NlpIK(panda, compile=False, **kwargs)


def test_sqpmethod_polish_keeps_a_valid_solution(panda, in_limits):
    nlp = NlpIK(panda, compile=False, backend="sqpmethod", restarts=5)
    T = panda.fk(np.array([0.3, 0.2, -0.1, -1.5, 0.2, 1.6, 0.4]))
    res = nlp.solve(T, seed=panda.mid)
    assert res.success and in_limits(panda, res.q)


def test_reach_sphere_is_conservative(panda):
    sphere = ReachSphere.from_chain(panda.chain)
    P = panda.fk_batch(panda.random_q(2000, np.random.default_rng(0)))[:, :3, 3]
    assert all(sphere.contains(p) for p in P)
    assert not sphere.contains(sphere.centre + (sphere.radius * 1.01, 0.0, 0.0))


def test_compiled_function_is_cached_on_disk(tmp_path, monkeypatch):
    monkeypatch.setenv("OPTGRASP_CACHE", str(tmp_path))
    x = ca.SX.sym("x", 2)
    fn = ca.Function("og_test_fn", [x], [ca.sin(x[0]) * x[1]])
    f1 = compiled(fn)
    assert cache_dir() == tmp_path
    files = list(tmp_path.glob("og_test_fn_*.so"))
    assert len(files) == 1
    stamp = files[0].stat().st_mtime_ns
    f2 = compiled(fn)
    assert files[0].stat().st_mtime_ns == stamp
    assert float(f1([0.5, 2.0])) == pytest.approx(np.sin(0.5) * 2.0)
    assert float(f2([0.5, 2.0])) == pytest.approx(np.sin(0.5) * 2.0)


def test_workspace_map_rejects_unreached_positions(panda):
    from optgrasp.workspace import build_workspace
    ws = build_workspace(panda, n_samples=20_000, voxel=0.05, seed=1).dilated(1)
    nlp = NlpIK(panda, compile=False, restarts=5, workspace=ws)
    q = np.array([0.3, 0.2, -0.1, -1.5, 0.2, 1.6, 0.4])
    assert nlp.solve(panda.fk(q), seed=panda.mid).success
    T = np.eye(4)
    T[:3, 3] = nlp.reach.centre + (0.0, 0.0, -0.99 * nlp.reach.radius)   # inside the sphere
    assert nlp.reach.contains(T[:3, 3]) and not ws.is_reachable(T[:3, 3])
    res = nlp.solve(T)
    assert res.status is IKStatus.UNREACHABLE and res.iterations == 0
    assert "workspace map" in res.detail
