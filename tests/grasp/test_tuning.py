from pathlib import Path

import numpy as np
import pytest

from optgrasp.errors import InvalidInput
from optgrasp.grasp.tuning import parse_grid, run_tune, tune, tune_table

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"


def test_parse_grid():
    assert parse_grid("travel=0,0.5; approach=0.3") == {"travel": [0.0, 0.5], "approach": [0.3]}
    for spec, match in [("speed=1", r"unknown weight 'speed'"), ("travel", r"name=v1,v2"),
                        ("travel=a", r"values must be numbers"),
                        ("travel=-1", r"must be finite numbers >= 0"), ("", r"grid is empty")]:
        with pytest.raises(InvalidInput, match=match):
            parse_grid(spec)


def test_tune_trades_travel_against_cost(robot):
    probs = [PROBLEMS / "milk_drink.toml", PROBLEMS / "juice_box.toml"]
    res = tune(probs, {"travel": [0.0, 20.0]}, robot)
    assert len(res.rows) == 2 and res.problems == tuple(str(p) for p in probs)
    lazy, tight = res.rows
    assert lazy.weights == {"travel": 0.0} and tight.weights == {"travel": 20.0}
    assert lazy.feasible_rate == tight.feasible_rate == 1.0
    # both problems start at the zero posture: pulling toward it shortens the travel
    assert tight.mean_travel <= lazy.mean_travel + 1e-9
    assert np.isfinite(lazy.mean_thesis_cost) and lazy.mean_time_s > 0
    assert len(tune_table(res).rows) == 2


def test_run_tune_reports_bad_input():
    out, code = run_tune([PROBLEMS / "milk_drink.toml"], "speed=1")
    assert code == 2 and "unknown weight 'speed'" in out
    out, code = run_tune([], "travel=1")
    assert code == 2 and "at least one problem" in out
