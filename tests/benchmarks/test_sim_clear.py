"""benchmarks/sim_clear.py in its small version: three MuJoCo scenes, every column that runs."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("mujoco")

REPO = Path(__file__).resolve().parents[2]


def test_the_small_clutter_trial_runs_and_writes_its_table(tmp_path):
    out = tmp_path / "sim_clear.json"
    env = {**os.environ, "PYTHONPATH": str(REPO / "src")}
    run = subprocess.run([sys.executable, str(REPO / "benchmarks" / "sim_clear.py"),
                          "--scenes", "3", "--out", str(out)], capture_output=True, text=True,
                         env=env, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    data = json.loads(out.read_text())
    assert data["scenes"] == 3 and len(data["specs"]) == 3
    assert data["strategies"] == ["clutter", "blind", "thesis"]
    assert len(data["results"]) == 3 * len(data["strategies"])
    for r in data["results"]:
        assert 0 <= r["cleared"] <= r["objects"] and r["rounds"] >= 1
        assert 0 <= r["disturbing_picks"] <= r["rounds"]
        assert len(r["rounds_detail"]) == r["rounds"]
        # the report's placements beside MuJoCo's, round by round
        rounds = r["rounds_detail"]
        assert r["placed"] == sum(rd["placed"] for rd in rounds)
        assert r["false_placed"] == sum(rd["placed"] and not rd["arrived"] for rd in rounds)
        assert r["unreported"] == sum(rd["arrived"] > 0 and not rd["placed"] for rd in rounds)
    for s in data["strategies"]:
        assert f"\n{s}:\n" in run.stdout and "total" in run.stdout
        assert {"placed", "false_placed", "unreported", "causes"} <= set(data["totals"][s])
    assert run.stdout.count("rounds that placed nothing, by cause: ") == 3
    assert "Paired t-test across scenes" in run.stdout
