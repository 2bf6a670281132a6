import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("mujoco")

from optgrasp.errors import InvalidInput
from optgrasp.robot import load_robot
from optgrasp.sim.experiment import (
    REGION,
    THESIS_SUCCESSES,
    draw_poses,
    mean_rate,
    paired_test,
    plan_trials,
    run_experiment,
    success_table,
)
from optgrasp.sim.plan import tuned_options

ROBOT = load_robot()


def test_the_thesis_numbers_give_its_means_and_t_test():
    t = {s: {o: (k, 10) for o, k in row.items()} for s, row in THESIS_SUCCESSES.items()}
    assert mean_rate(t["position_only"]) == pytest.approx(0.214, abs=1e-3)
    assert mean_rate(t["thesis"]) == pytest.approx(0.7286, abs=1e-3)  # 72.8 % in the thesis
    res = paired_test(t, "position_only", "thesis")
    assert res.t == pytest.approx(-5.2143, abs=1e-4) and res.p == pytest.approx(0.00198, abs=1e-5)


@settings(max_examples=20, deadline=None)
@given(st.integers(1, 50), st.integers(0, 2**32 - 1))
def test_poses_lie_in_the_region_and_repeat_with_the_seed(n, seed):
    a = draw_poses(n, np.random.default_rng(seed))
    assert a == draw_poses(n, np.random.default_rng(seed)) and len(a) == n
    for p in a:
        assert REGION[0][0] <= p.x <= REGION[0][1] and REGION[1][0] <= p.y <= REGION[1][1]
        assert -math.pi / 2 <= p.yaw < math.pi / 2


def test_small_experiment_shares_placements_across_strategies():
    res = run_experiment(ROBOT, objects=("juice box", "milk drink"), trials=2, seed=3)
    assert len(res) == 2 * 2 * 3
    for obj in ("juice box", "milk drink"):
        by = {}
        for r in res:
            if r.object_name == obj:
                by.setdefault(r.strategy, []).append((r.x, r.y, r.yaw))
        assert by["position_only"] == by["thesis"] == by["optimised"]
    table = success_table(res)
    assert set(table) == {"position_only", "thesis", "optimised"}
    for s, row in table.items():
        assert {o: n for o, (_, n) in row.items()} == {"juice box": 2, "milk drink": 2}
        assert sum(k for k, _ in row.values()) == sum(r.success for r in res if r.strategy == s)
    # upright boxes and cans of the catalogue are what the optimised planner is built for
    assert mean_rate(table["optimised"]) >= 0.5


def test_paired_test_of_identical_rates_is_undefined():
    row = {"a": (1, 2), "b": (2, 2)}
    res = paired_test({"x": row, "y": row}, "x", "y")
    assert math.isnan(res.t) and math.isnan(res.p) and res.objects == 2


def test_bad_inputs_name_the_value():
    with pytest.raises(InvalidInput, match="positive integer, got 0"):
        draw_poses(0, np.random.default_rng(0))
    with pytest.raises(InvalidInput, match="unknown catalogue object 'vase'"):
        run_experiment(ROBOT, objects=("vase",))
    with pytest.raises(InvalidInput, match="strategy must be one of .* got 'luck'"):
        run_experiment(ROBOT, objects=("book",), strategies=("luck",))
    with pytest.raises(InvalidInput, match="strategy 'z' is not in the table"):
        paired_test({"x": {}}, "x", "z")
    with pytest.raises(InvalidInput, match="at least 2 objects in common, got 1"):
        paired_test({"x": {"a": (1, 2)}, "y": {"a": (0, 2)}}, "x", "y")
    with pytest.raises(InvalidInput, match="no objects to average"):
        mean_rate({})


def _outcome(r):
    """A trial's result without its measured wall-clock times, its measured lengths (m)
    and times (s) to the nanometre and nanosecond: two processes may differ in the last
    bits of a floating-point sum (2e-15 m in the lift was seen)."""
    return replace(r, plan_time_s=0.0, physics_time_s=0.0, lift=round(r.lift, 9),
                   track_error=round(r.track_error, 9), sim_time_s=round(r.sim_time_s, 9))


def test_two_worker_processes_give_the_serial_results_in_trial_order():
    kw = {"objects": ("juice box", "milk drink"), "trials": 1, "strategies": ("thesis",),
          "seed": 5}
    columns = {"tuned": tuned_options()}
    serial = run_experiment(ROBOT, **kw, columns=columns)
    parallel = run_experiment(ROBOT, **kw, columns=columns, workers=2)
    assert [_outcome(r) for r in parallel] == [_outcome(r) for r in serial]
    assert [r.strategy for r in serial] == ["thesis", "thesis", "tuned", "tuned"]
    # a column's trials share the placements of the others
    assert [(r.x, r.y, r.yaw) for r in serial[:2]] == [(r.x, r.y, r.yaw) for r in serial[2:]]
    assert [t.index for t in plan_trials(**kw)] == [0, 1]
    with pytest.raises(InvalidInput, match="workers must be a positive integer, got 0"):
        run_experiment(ROBOT, **kw, workers=0)
    with pytest.raises(InvalidInput, match="a column needs a name other than the strategies'"):
        run_experiment(ROBOT, **kw, columns={"thesis": {}})
