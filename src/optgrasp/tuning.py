"""Tuning the grasp weights for a task: a grid of weights over a set of problems.

Each problem's scene is rendered (or loaded) and perceived once; every
combination of the grid's values is then planned on every problem. The
trade-off per combination: feasible rate, mean thesis cost of the grasp
configuration, mean joint travel (|q - q_current|, Euclidean, rad, from the
problem's ``q_current`` or the zero posture) and mean planning time.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from optgrasp.errors import InvalidInput
from optgrasp.grasp.planner import plan_grasp
from optgrasp.grasp.settings import GraspWeights
from optgrasp.ik.cost import CostWeights
from optgrasp.parallel import check_workers, run_trials
from optgrasp.problems import Problem, build_scene, load_problem
from optgrasp.robot import load_robot

#: Weight names a grid may vary (``joint_alpha`` is the thesis cost's alpha).
TUNABLE = tuple(f.name for f in fields(GraspWeights) if f.name != "joint") + ("joint_alpha",)


@dataclass(frozen=True)
class TuneRow:
    """One weight combination and its trade-off over the problems."""

    weights: dict[str, float]
    feasible_rate: float
    mean_thesis_cost: float
    mean_travel: float
    mean_time_s: float


@dataclass(frozen=True)
class TuneResult:
    """Every combination, in grid order, and the problems they were evaluated on."""

    rows: tuple[TuneRow, ...]
    problems: tuple[str, ...]


def parse_grid(spec: str) -> dict[str, list[float]]:
    """``"travel=0,0.1,1;approach=0.3"`` -> ``{"travel": [0, 0.1, 1], "approach": [0.3]}``."""
    grid: dict[str, list[float]] = {}
    for part in filter(None, (p.strip() for p in spec.split(";"))):
        name, sep, values = part.partition("=")
        name = name.strip()
        if not sep or not values.strip():
            raise InvalidInput(f"grid entry {part!r} must look like name=v1,v2,...")
        try:
            grid[name] = [float(v) for v in values.split(",")]
        except ValueError as exc:
            raise InvalidInput(f"grid entry {part!r}: values must be numbers") from exc
    return check_grid(grid)


def check_grid(grid: Mapping[str, Sequence[float]]) -> dict[str, list[float]]:
    """The grid as lists, or :class:`InvalidInput` naming an unknown weight or a bad value."""
    if not grid:
        raise InvalidInput(f"the grid is empty; vary some of {TUNABLE}")
    out = {}
    for name, values in grid.items():
        if name not in TUNABLE:
            raise InvalidInput(f"unknown weight {name!r} in the grid; tunable: {TUNABLE}")
        vals = [float(v) for v in values]
        if not vals or any(not np.isfinite(v) or v < 0 for v in vals):
            raise InvalidInput(f"grid values of {name!r} must be finite numbers >= 0, "
                               f"got {list(values)!r}")
        out[name] = vals
    return out


def _weights(base: GraspWeights, combo: dict[str, float]) -> GraspWeights:
    w = replace(base, **{k: v for k, v in combo.items() if k != "joint_alpha"})
    if "joint_alpha" in combo:
        j = base.joint
        w = replace(w, joint=CostWeights(combo["joint_alpha"], j.joint, j.reference,
                                         j.seed_weight))
    return w


@dataclass(frozen=True)
class _Prepared:
    """The robot and every problem's perceived scene, object and reference posture."""

    robot: Any
    problems: tuple


def _combo_row(prep: _Prepared, combo: dict[str, float]) -> TuneRow:
    """One combination of the grid planned on every problem."""
    ok, costs, travel, times = 0, [], [], []
    for p, scene, obj, ref in prep.problems:
        if obj is None:
            continue
        plan = plan_grasp(prep.robot, obj, scene, _weights(p.weights, combo), p.gripper,
                          p.q_current, settings=p.settings)
        times.append(plan.time_s)
        if plan.success:
            ok += 1
            costs.append(plan.thesis_cost)
            travel.append(float(np.linalg.norm(plan.q - ref)))
    return TuneRow(combo, ok / len(prep.problems), float(np.mean(costs)) if costs else np.inf,
                   float(np.mean(travel)) if travel else np.inf,
                   float(np.mean(times)) if times else 0.0)


def tune(problems: Sequence[Any], grid: Mapping[str, Sequence[float]], robot=None, *,
         workers: int | None = None, ray_address: str | None = None,
         progress: bool = False) -> TuneResult:
    """Evaluate every combination of ``grid`` (weight name -> values) on ``problems``
    (:class:`~optgrasp.problems.Problem` objects or paths of problem files). The
    combinations run on ``workers`` local processes or a Ray cluster at ``ray_address``
    (:func:`~optgrasp.parallel.run_trials`); the rows come in grid order and, but for the
    planning times, do not depend on either. ``progress`` shows a bar of combinations."""
    grid = check_grid(grid)
    check_workers(workers, ray_address)
    if not problems:
        raise InvalidInput("tune needs at least one problem")
    robot = robot or load_robot()
    loaded = [p if isinstance(p, Problem) else load_problem(p) for p in problems]
    prepared = []
    for p in loaded:
        scene, objs = build_scene(p, robot)
        ref = np.zeros(robot.nq) if p.q_current is None else np.asarray(p.q_current, float)
        prepared.append((p, scene, objs[0] if objs else None, ref))
    names = list(grid)
    combos = [dict(zip(names, values, strict=True))
              for values in itertools.product(*(grid[n] for n in names))]
    rows = run_trials(_combo_row, combos, _Prepared(robot, tuple(prepared)), workers=workers,
                      ray_address=ray_address, progress=progress,
                      description="weight combinations")
    return TuneResult(tuple(rows), tuple(str(p.path) for p in loaded))


def tune_table(result: TuneResult) -> Any:
    """A rich table of the trade-off, one row per combination."""
    from rich.table import Table

    t = Table(title=f"grasp weights over {len(result.problems)} problem(s)")
    names = list(result.rows[0].weights) if result.rows else []
    for n in names:
        t.add_column(n, justify="right")
    for col in ("feasible", "thesis cost", "travel [rad]", "time [ms]"):
        t.add_column(col, justify="right")
    for r in result.rows:
        t.add_row(*(f"{r.weights[n]:g}" for n in names), f"{100 * r.feasible_rate:.0f} %",
                  f"{r.mean_thesis_cost:.3f}", f"{r.mean_travel:.3f}",
                  f"{r.mean_time_s * 1e3:.1f}")
    return t
