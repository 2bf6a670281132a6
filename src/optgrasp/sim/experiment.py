"""The thesis' grasp experiment in simulation: objects x trials x strategies, and its statistics.

Every strategy sees the same random poses and the same depth-noise seeds.
Poses are drawn uniformly in :data:`REGION` (base frame, m; inside the
tabletop region the arm reaches and the head camera sees whole at its default
tilt) with a yaw uniform in [-pi/2, pi/2) (a box is symmetric under pi).
The statistics follow the thesis' Tables 6.6 and 6.7: successes per object
and a paired t-test across objects between two strategies.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np
from scipy import stats

from optgrasp.errors import InvalidInput
from optgrasp.parallel import check_workers, run_trials
from optgrasp.perception.synthetic import CATALOGUE
from optgrasp.sim.camera import Kinect
from optgrasp.sim.plan import STRATEGIES
from optgrasp.sim.scene import build_scene
from optgrasp.sim.trial import TrialResult, TrialSettings, run_trial

#: x and y ranges (m, base frame) of the object's centre
REGION = ((0.37, 0.45), (-0.32, -0.12))

#: the thesis' successes out of 10 (facts, section 5)
THESIS_SUCCESSES = {
    "position_only": {"cereal box": 1, "juice box": 6, "milk drink": 7, "game controller": 0,
                      "chocolate bar": 0, "book": 0, "paper bag": 1},
    "thesis": {"cereal box": 6, "juice box": 8, "milk drink": 8, "game controller": 7,
               "chocolate bar": 7, "book": 7, "paper bag": 8},
}


@dataclass(frozen=True)
class Pose:
    """An object's placement: centre (x, y) in m, yaw in rad, and its noise seed."""

    x: float
    y: float
    yaw: float
    seed: int


def draw_poses(n: int, rng: np.random.Generator) -> tuple[Pose, ...]:
    """``n`` placements uniform in :data:`REGION`, yaw uniform in [-pi/2, pi/2)."""
    if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 1:
        raise InvalidInput(f"number of trials must be a positive integer, got {n!r}")
    (x0, x1), (y0, y1) = REGION
    xs, ys = rng.uniform(x0, x1, n), rng.uniform(y0, y1, n)
    yaws = rng.uniform(-math.pi / 2, math.pi / 2, n)
    seeds = rng.integers(0, 2**31, n)
    return tuple(Pose(float(a), float(b), float(c), int(s))
                 for a, b, c, s in zip(xs, ys, yaws, seeds, strict=True))


@dataclass(frozen=True)
class Trial:
    """One trial of an experiment: ``strategy`` on catalogue object ``object_name`` at
    ``pose`` (its ``seed`` draws the depth noise); ``index`` is its place in the run;
    ``column`` names a set of the optimised strategy's pick options of the run (see
    :func:`run_experiment`'s ``columns``) and labels the result, "" for the plain one."""

    index: int
    object_name: str
    strategy: str
    pose: Pose
    column: str = ""


def plan_trials(objects: tuple[str, ...] | None = None, trials: int = 10,
                strategies: tuple[str, ...] = STRATEGIES, seed: int = 0) -> tuple[Trial, ...]:
    """The trials of :func:`run_experiment`, in its order (object, strategy, placement); the
    placements of an object are shared by the strategies and depend only on ``seed``,
    ``objects`` and ``trials``."""
    objects = tuple(CATALOGUE) if objects is None else tuple(objects)
    for o in objects:
        if o not in CATALOGUE:
            raise InvalidInput(f"unknown catalogue object {o!r} (known: {sorted(CATALOGUE)})")
    for s in strategies:
        if s not in STRATEGIES:
            raise InvalidInput(f"strategy must be one of {STRATEGIES}, got {s!r}")
    rng = np.random.default_rng(seed)
    out: list[Trial] = []
    for name in objects:
        poses = draw_poses(trials, rng)
        out += [Trial(len(out) + k, name, s, p)
                for k, (s, p) in enumerate((s, p) for s in strategies for p in poses)]
    return tuple(out)


class TrialRunner:
    """What every trial of a run shares (robot, settings, the optimised strategy's pick
    options) and, per process, one MuJoCo scene and camera per object, built on first use
    and reset by every trial."""

    def __init__(self, robot, settings: TrialSettings | None = None,
                 pick_options: dict | None = None,
                 columns: Mapping[str, dict] | None = None) -> None:
        self.robot, self.pick_options = robot, pick_options
        self.columns = dict(columns or {})
        self.settings = TrialSettings() if settings is None else settings
        self._scenes: dict[str, tuple] = {}

    def __getstate__(self) -> dict:
        return {"robot": self.robot, "settings": self.settings, "pick_options": self.pick_options,
                "columns": self.columns}

    def __setstate__(self, state: dict) -> None:
        self.__init__(**state)

    def scene(self, name: str) -> tuple:
        """The (SimScene, Kinect) of catalogue object ``name`` in this process."""
        if name not in self._scenes:
            sim = build_scene(self.robot, name)
            self._scenes[name] = (sim, Kinect(sim))
        return self._scenes[name]

    def __call__(self, trial: Trial) -> TrialResult:
        sim, cam = self.scene(trial.object_name)
        p = trial.pose
        if trial.column:
            options = self.columns[trial.column]
        else:
            options = self.pick_options if trial.strategy == "optimised" else None
        r = run_trial(self.robot, sim, cam, trial.strategy, p.x, p.y, p.yaw, p.seed,
                      self.settings, options)
        return replace(r, strategy=trial.column) if trial.column else r


def run_one(runner: TrialRunner, trial: Trial) -> TrialResult:
    """``runner(trial)``: the function :func:`~optgrasp.parallel.run_trials` calls."""
    return runner(trial)


def run_experiment(robot, objects: tuple[str, ...] | None = None, trials: int = 10,
                   strategies: tuple[str, ...] = STRATEGIES, seed: int = 0,
                   settings: TrialSettings | None = None,
                   pick_options: dict | None = None, *,
                   columns: Mapping[str, dict] | None = None, workers: int | None = None,
                   ray_address: str | None = None,
                   progress: bool = False) -> tuple[TrialResult, ...]:
    """Run ``trials`` placements of each of ``objects`` (default the whole catalogue) with
    each of ``strategies`` (the trials of :func:`plan_trials`, in that order).
    ``pick_options`` go to the optimised strategy's :func:`~optgrasp.pipeline.pick`;
    each of ``columns`` (name -> pick options) is one more run of the optimised strategy
    on the same placements with those options, after the others, its results labelled
    with its name.
    ``workers`` local processes or a Ray cluster at ``ray_address`` run the trials (see
    :func:`~optgrasp.parallel.run_trials`); the results do not depend on either, apart
    from the measured times. ``progress`` shows a bar of finished trials."""
    check_workers(workers, ray_address)
    columns = dict(columns or {})
    for name in columns:
        if not isinstance(name, str) or not name or name in STRATEGIES:
            raise InvalidInput(f"a column needs a name other than the strategies', got {name!r}")
    plan = list(plan_trials(objects, trials, strategies, seed))
    for name in columns:
        plan += [replace(t, index=len(plan) + k, column=name) for k, t in
                 enumerate(plan_trials(objects, trials, ("optimised",), seed))]
    runner = TrialRunner(robot, settings, pick_options, columns)
    return tuple(run_trials(run_one, plan, runner, workers=workers, ray_address=ray_address,
                            progress=progress, description="MuJoCo trials"))


def success_table(results: tuple[TrialResult, ...]) -> dict[str, dict[str, tuple[int, int]]]:
    """{strategy: {object: (successes, trials)}} in the order the results came."""
    table: dict[str, dict[str, list[int]]] = {}
    for r in results:
        cell = table.setdefault(r.strategy, {}).setdefault(r.object_name, [0, 0])
        cell[0] += int(r.success)
        cell[1] += 1
    return {s: {o: (c[0], c[1]) for o, c in row.items()} for s, row in table.items()}


def mean_rate(row: dict[str, tuple[int, int]]) -> float:
    """Mean over objects of the per-object success rates (the thesis' mean, in [0, 1])."""
    if not row:
        raise InvalidInput("no objects to average")
    return float(np.mean([k / n for k, n in row.values()]))


@dataclass(frozen=True)
class PairedTest:
    """Paired t-test across objects of the per-object success rates of ``a`` and ``b``
    (t of a - b; NaN when the differences do not vary)."""

    a: str
    b: str
    t: float
    p: float
    objects: int


def paired_test(table: dict[str, dict[str, tuple[int, int]]], a: str, b: str) -> PairedTest:
    """The thesis' Table 6.7 test between strategies ``a`` and ``b`` of ``table``."""
    for s in (a, b):
        if s not in table:
            raise InvalidInput(f"strategy {s!r} is not in the table (has {sorted(table)})")
    names = [o for o in table[a] if o in table[b]]
    if len(names) < 2:
        raise InvalidInput(f"a paired test needs at least 2 objects in common, got {len(names)}")
    ra = np.array([table[a][o][0] / table[a][o][1] for o in names])
    rb = np.array([table[b][o][0] / table[b][o][1] for o in names])
    if np.allclose(ra - rb, (ra - rb)[0]):
        return PairedTest(a, b, math.nan, math.nan, len(names))
    res = stats.ttest_rel(ra, rb)
    return PairedTest(a, b, float(res.statistic), float(res.pvalue), len(names))
