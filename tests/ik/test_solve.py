import numpy as np
import pytest

from optgrasp.errors import InvalidInput
from optgrasp.ik import CostWeights, IKStatus, get_solver, solve_ik

Q = np.array([0.2, 0.4, -0.3, 1.1, 0.5, 0.3, -0.4])


def test_auto_uses_the_closed_form_on_justina(justina):
    res = solve_ik(justina, justina.fk(Q))
    assert res.success and res.method == "geometric"
    assert res.position_error < 1e-9


def test_auto_uses_the_nlp_elsewhere(panda):
    T = panda.fk(np.array([0.3, 0.2, -0.1, -1.5, 0.2, 1.6, 0.4]))
    res = solve_ik(panda, T, compile=False)
    assert res.success and res.method == "nlp"


@pytest.mark.parametrize("method", ["geometric", "nlp", "qp"])
def test_every_method_solves_justina(justina, in_limits, method):
    opts = {"compile": False} if method == "nlp" else {}
    res = solve_ik(justina, justina.fk(Q), method=method, seed=Q + 0.05, **opts)
    assert res.success and res.method == method and in_limits(justina, res.q)


def test_tolerances_are_parameters(justina):
    res = solve_ik(justina, justina.fk(Q), method="qp", seed=Q + 0.05,
                   position_tolerance=1e-7, orientation_tolerance=1e-6)
    assert res.success and res.position_error <= 1e-7 and res.orientation_error <= 1e-6


def test_solvers_are_reused(justina):
    assert get_solver(justina, "geometric") is get_solver(justina, "geometric")


def test_unsolvable_target_is_a_status_for_auto(justina, unsolvable_target):
    res = solve_ik(justina, unsolvable_target(justina), compile=False, restarts=2)
    assert res.status in (IKStatus.UNREACHABLE, IKStatus.NO_CONVERGENCE)


def test_unknown_method(justina):
    with pytest.raises(InvalidInput, match="unknown IK method 'newton'"):
        solve_ik(justina, np.eye(4), method="newton")


@pytest.mark.parametrize("seed, match", [
    (np.zeros(6), r"seed must have shape \(7,\)"),
    (np.full(7, np.nan), "seed contains NaN"),
    (np.array([3.0, 0, 0, 0, 0, 0, 0]), r"seed is outside the joint limits at \['right_arm_j1'\]"),
])
def test_bad_seed(justina, seed, match):
    with pytest.raises(InvalidInput, match=match):
        solve_ik(justina, justina.fk(Q), seed=seed)


def test_seeds_on_the_limits_and_as_lists_are_accepted(justina):
    T = justina.fk(Q)
    for seed in (justina.lower.copy(), justina.upper.copy(), list(justina.mid)):
        assert solve_ik(justina, T, seed=seed).success
    with pytest.raises(InvalidInput, match=r"outside the joint limits at \['right_arm_j7'\]"):
        solve_ik(justina, T, seed=np.append(justina.mid[:6], justina.upper[6] + 1e-9))


@pytest.mark.parametrize("target, match", [
    (np.eye(3), "4x4"), (np.full((4, 4), np.nan), "NaN"),
    (np.diag([1.0, 2.0, 1.0, 1.0]), "not orthonormal")])
def test_bad_target(justina, target, match):
    with pytest.raises(InvalidInput, match=match):
        solve_ik(justina, target)


def test_bad_weights_type(justina):
    with pytest.raises(InvalidInput, match="weights must be a CostWeights, got dict"):
        solve_ik(justina, justina.fk(Q), weights={"alpha": 1.0})


def test_weights_reach_the_solver(justina):
    w = CostWeights(alpha=2.0)
    res = solve_ik(justina, justina.fk(Q), weights=w)
    assert res.cost == pytest.approx(2.0 * np.abs(res.q).sum())


def test_solve_ik_runs_the_golden_search_unless_told(justina):
    T = justina.fk(np.array([0.3, 0.5, 0.4, 1.2, -0.3, 0.6, 0.2]))
    assert solve_ik(justina, T, "geometric").settings["search"] == "golden"
    assert solve_ik(justina, T).settings["search"] == "golden"
    assert solve_ik(justina, T, "geometric", search="grid").settings["search"] == "grid"
