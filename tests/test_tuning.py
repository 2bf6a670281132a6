from pathlib import Path

import numpy as np
import pytest

from optgrasp.cli import main
from optgrasp.errors import InvalidInput
from optgrasp.tuning import parse_grid, tune, tune_table

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def test_parse_grid():
    assert parse_grid("travel=0,0.5; approach=0.3") == {"travel": [0.0, 0.5], "approach": [0.3]}
    for spec, match in [("speed=1", r"unknown weight 'speed'"), ("travel", r"name=v1,v2"),
                        ("travel=a", r"values must be numbers"),
                        ("travel=-1", r"must be finite numbers >= 0"), ("", r"grid is empty")]:
        with pytest.raises(InvalidInput, match=match):
            parse_grid(spec)


def test_tune_trades_travel_against_cost(robot):
    from dataclasses import replace

    from optgrasp.problems import load_problem
    from optgrasp.profile import JUSTINA_READY

    paths = [PROBLEMS / "milk_drink.toml", PROBLEMS / "juice_box.toml"]
    # the arm starts at the ready posture (the zero posture hangs below the table, where
    # a strong pull would only find grasps that the arm-table check rejects)
    probs = [replace(load_problem(p), q_current=np.array(JUSTINA_READY)) for p in paths]
    res = tune(probs, {"travel": [0.0, 20.0]}, robot)
    assert len(res.rows) == 2 and res.problems == tuple(str(p) for p in paths)
    lazy, tight = res.rows
    assert lazy.weights == {"travel": 0.0} and tight.weights == {"travel": 20.0}
    assert lazy.feasible_rate == tight.feasible_rate == 1.0
    # pulling toward the current posture shortens the travel and costs joint magnitude
    assert tight.mean_travel < lazy.mean_travel
    assert tight.mean_thesis_cost >= lazy.mean_thesis_cost - 1e-9
    assert np.isfinite(lazy.mean_thesis_cost) and lazy.mean_time_s > 0
    assert len(tune_table(res).rows) == 2


def test_tune_reports_bad_input(capsys):
    with pytest.raises(InvalidInput, match="unknown weight 'speed'"):
        tune([PROBLEMS / "milk_drink.toml"], parse_grid("speed=1"))
    with pytest.raises(InvalidInput, match="at least one problem"):
        tune([], parse_grid("travel=1"))
    assert main(["tune", str(PROBLEMS / "milk_drink.toml"), "--grid", "speed=1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown weight 'speed'" in err[0]


def test_tune_command_prints_the_trade_off(capsys):
    grid = "travel=0,1"
    assert main(["tune", str(PROBLEMS / "milk_drink.toml"), "--grid", grid]) == 0
    out = capsys.readouterr().out
    assert "travel" in out and "feasible" in out


def _untimed(result):
    return [(r.weights, r.feasible_rate, r.mean_thesis_cost, r.mean_travel) for r in result.rows]


def test_tune_on_two_worker_processes_gives_the_serial_rows_in_grid_order(robot):
    probs = [PROBLEMS / "milk_drink.toml"]
    grid = {"travel": [0.0, 5.0], "approach": [0.3, 3.0]}
    serial = tune(probs, grid, robot)
    parallel = tune(probs, grid, robot, workers=2)
    assert _untimed(parallel) == _untimed(serial)
    assert [r.weights for r in parallel.rows] == [
        {"travel": t, "approach": a} for t in (0.0, 5.0) for a in (0.3, 3.0)]
    with pytest.raises(InvalidInput, match="workers must be a positive integer, got -1"):
        tune(probs, grid, robot, workers=-1)


def test_tune_command_takes_workers_and_checks_them(capsys):
    path = str(PROBLEMS / "milk_drink.toml")
    assert main(["tune", path, "--grid", "travel=0,1", "--workers", "2"]) == 0
    assert "feasible" in capsys.readouterr().out
    assert main(["tune", path, "--grid", "travel=0,1", "--workers", "0"]) == 2
    assert "workers must be a positive integer, got 0" in capsys.readouterr().err


def test_tune_on_a_local_ray_instance_with_two_workers_gives_the_serial_rows(robot):
    ray = pytest.importorskip("ray")
    probs = [PROBLEMS / "milk_drink.toml"]
    grid = {"travel": [0.0, 5.0], "centring": [0.02, 1.0]}
    serial = tune(probs, grid, robot)
    on_ray = tune(probs, grid, robot, workers=2, ray_address="local")
    assert not ray.is_initialized()          # the instance tune started is shut down
    assert _untimed(on_ray) == _untimed(serial)
