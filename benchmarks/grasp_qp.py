"""The grasp SQP's inner QP: proxsuite's ProxQP against the hand-written active-set loop.

The QPs are the ones the SQP of ``plan_grasp`` produces: every plan of the
problems in ``problems/*.toml`` (rendered and perceived as the command line does)
and of synthetic true boxes (the catalogue's objects, plus boxes 80-90 mm across,
at random positions and yaws in the design's tabletop region) is planned once with
each solver driving the SQP, and every inner QP is recorded. Each recorded SQP
solve's QPs are then replayed, in order, through both solvers (ProxQP warm-started
from its previous step as in the SQP, the active-set loop stateless):

* agreement: max |d_prox - d_active|, objective difference, and each solver's
  constraint violation (max |J d + e|, largest step past the box); per QP
  median, p95 and max;
* time per QP (median, p95) of each solver on the same QPs;
* whole-plan time (``plan_grasp``, median and p95) with each solver, the two
  planned alternately on every object, ``--repeat`` times, plus how many plans
  succeed and their cost difference.

    PYTHONPATH=src python benchmarks/grasp_qp.py [--synthetic N] [--repeat R] [--quick]

Times are wall-clock on a shared machine; the two solvers always run interleaved,
so a load change affects both. JSON to ``benchmarks/results/grasp_qp.json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import glob
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

from optgrasp.grasp import sqp_step
from optgrasp.grasp.gripper import JUSTINA_GRIPPER
from optgrasp.grasp.planner import plan_for_target, plan_grasp
from optgrasp.grasp.settings import GraspWeights, PlannerSettings
from optgrasp.grasp.target import box_target
from optgrasp.perception.synthetic import CATALOGUE
from optgrasp.problems import build_scene, load_problem
from optgrasp.robot import load_robot

SOLVERS = ("proxqp", "active_set")
ROOT = Path(__file__).resolve().parent.parent


class Recorder:
    """A step factory for :data:`sqp_step.STEPS` that records every QP of every SQP solve."""

    def __init__(self, base: str) -> None:
        self.base = base
        self.solves: list[list[sqp_step.StepQP]] = []

    def __call__(self, m: int, k: int):
        inner = sqp_step.make_step(self.base, m, k)
        seq: list[sqp_step.StepQP] = []
        self.solves.append(seq)

        def step(qp: sqp_step.StepQP):
            seq.append(dataclasses.replace(qp, H=qp.H.copy(), g=qp.g.copy(), J=qp.J.copy(),
                                           e=qp.e.copy(), x=qp.x.copy()))
            return inner(qp)
        return step


def _box_pose(x: float, y: float, yaw: float, z: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = [x, y, z]
    return T


def synthetic_cases(n: int, seed: int) -> list[tuple[str, object]]:
    """``n`` true boxes (targets): catalogue objects and 80-90 mm wide boxes, random poses in
    x 0.30-0.45 m, y -0.35 to -0.10 m, any yaw, on a table at 0.75 m."""
    rng = np.random.default_rng(seed)
    sizes = [(m.name, m.shape, m.size) for m in CATALOGUE.values()]
    sizes += [("wide box 85 mm", "box", (0.16, 0.085, 0.05)),
              ("wide box 88 mm", "box", (0.18, 0.088, 0.20))]
    out = []
    for i in range(n):
        name, shape, size = sizes[i % len(sizes)]
        T = _box_pose(rng.uniform(0.30, 0.45), rng.uniform(-0.35, -0.10),
                      rng.uniform(-math.pi, math.pi), 0.75 + size[2] / 2)
        out.append((f"synthetic {name} #{i}", box_target(T, size, shape, table_height=0.75)))
    return out


def problem_cases(robot, paths) -> list[tuple[str, tuple]]:
    """(name, (object, scene, problem)) of every problem whose scene has an object."""
    out = []
    for p in paths:
        prob = load_problem(p)
        scene, objs = build_scene(prob, robot)
        if objs:
            out.append((Path(p).name, (objs[0], scene, prob)))
    return out


def plan_case(robot, case, solver: str):
    """Plan ``case`` (a target or a problem's (object, scene, problem)) with ``solver``."""
    if isinstance(case, tuple):
        obj, scene, prob = case
        settings = dataclasses.replace(prob.settings, qp_solver=solver)
        return plan_grasp(robot, obj, scene, prob.weights, prob.gripper, prob.q_current,
                          settings=settings)
    settings = PlannerSettings(qp_solver=solver)
    return plan_for_target(robot, case, GraspWeights(), JUSTINA_GRIPPER, None, settings)


def record(robot, cases) -> dict[str, list[list[sqp_step.StepQP]]]:
    """Every SQP solve's QPs (in order) of one plan of each case, per driving solver."""
    out = {}
    for solver in SOLVERS:
        rec = Recorder(solver)
        sqp_step.STEPS["recording"] = rec
        try:
            for _, case in cases:
                plan_case(robot, case, "recording")
        finally:
            del sqp_step.STEPS["recording"]
        out[solver] = [seq for seq in rec.solves if seq]
    return out


def replay(solves: list[list[sqp_step.StepQP]]) -> dict[str, np.ndarray]:
    """Both solvers on every recorded QP: per-QP times (s), steps' agreement, violations."""
    rows = {k: [] for k in ("t_proxqp", "t_active_set", "dx", "dobj", "eq_proxqp",
                            "eq_active_set", "box_proxqp", "box_active_set")}
    for seq in solves:
        m, k = seq[0].x.size, seq[0].e.size
        prox, active = sqp_step.ProxStep(m, k), sqp_step.ActiveSetStep(m, k)
        for qp in seq:
            t0 = time.perf_counter()
            d_p = prox(qp)
            t1 = time.perf_counter()
            d_a = active(qp)
            t2 = time.perf_counter()
            rows["t_proxqp"].append(t1 - t0)
            rows["t_active_set"].append(t2 - t1)
            rows["dx"].append(float(np.max(np.abs(d_p - d_a))))
            rows["dobj"].append(qp.objective(d_p) - qp.objective(d_a))
            for name, d in (("proxqp", d_p), ("active_set", d_a)):
                eq, box = qp.violation(d)
                rows[f"eq_{name}"].append(eq)
                rows[f"box_{name}"].append(box)
    return {k: np.asarray(v) for k, v in rows.items()}


def whole_plans(robot, cases, repeat: int) -> dict[str, dict]:
    """plan_grasp times (s), success and cost of each case with each solver, interleaved."""
    res = {s: {"time": [], "success": [], "cost": []} for s in SOLVERS}
    for r in range(repeat):
        for _, case in cases:
            order = SOLVERS if r % 2 == 0 else SOLVERS[::-1]
            for solver in order:
                t0 = time.perf_counter()
                plan = plan_case(robot, case, solver)
                dt = time.perf_counter() - t0
                res[solver]["time"].append(dt)
                if r == 0:
                    res[solver]["success"].append(plan.success)
                    res[solver]["cost"].append(plan.cost)
    return res


def stats(v) -> dict:
    v = np.asarray(v, dtype=float)
    return {"median": float(np.median(v)), "p95": float(np.percentile(v, 95)),
            "max": float(np.max(v)), "n": int(v.size)}


def summary(replays: dict, plans: dict) -> dict:
    out = {"qp": {}, "plans": {}}
    for driver, rows in replays.items():
        out["qp"][driver] = {k: stats(np.abs(v) if k == "dobj" else v) for k, v in rows.items()}
        out["qp"][driver]["dobj_signed"] = stats(rows["dobj"])
    for s in SOLVERS:
        out["plans"][s] = {"time": stats(plans[s]["time"]),
                           "success": int(np.sum(plans[s]["success"])),
                           "cases": len(plans[s]["success"])}
    a, b = (np.asarray(plans[s]["cost"]) for s in SOLVERS)
    both = np.isfinite(a) & np.isfinite(b)
    out["plans"]["cost_diff_proxqp_minus_active_set"] = stats(a[both] - b[both]) \
        if both.any() else {}
    return out


def print_tables(s: dict) -> None:
    for driver, q in s["qp"].items():
        print(f"\ninner QPs recorded with the SQP driven by {driver} ({q['dx']['n']} QPs)")
        print(f"{'':34s} {'median':>10s} {'p95':>10s} {'max':>10s}")
        for key, label in (("t_proxqp", "time per QP, proxqp (us)"),
                           ("t_active_set", "time per QP, active_set (us)")):
            v = q[key]
            print(f"{label:34s} {v['median'] * 1e6:10.1f} {v['p95'] * 1e6:10.1f} "
                  f"{v['max'] * 1e6:10.1f}")
        for key, label in (("dx", "max |d_prox - d_active|"), ("dobj", "|objective diff|"),
                           ("eq_proxqp", "max |J d + e|, proxqp"),
                           ("eq_active_set", "max |J d + e|, active_set"),
                           ("box_proxqp", "step past the box, proxqp"),
                           ("box_active_set", "step past the box, active_set")):
            v = q[key]
            print(f"{label:34s} {v['median']:10.2e} {v['p95']:10.2e} {v['max']:10.2e}")
        d = q["dobj_signed"]
        print(f"{'objective prox - active (signed)':34s} {d['median']:10.2e} {d['p95']:10.2e} "
              f"{d['max']:10.2e}")
    print(f"\nwhole plans (plan_grasp) {'median ms':>10s} {'p95 ms':>10s} {'success':>10s}")
    for solver in SOLVERS:
        p = s["plans"][solver]
        print(f"{solver:25s} {p['time']['median'] * 1e3:10.1f} {p['time']['p95'] * 1e3:10.1f} "
              f"{p['success']:>5d}/{p['cases']}")
    c = s["plans"]["cost_diff_proxqp_minus_active_set"]
    if c:
        print(f"plan cost, proxqp - active_set: median {c['median']:+.2e}, p95 {c['p95']:+.2e}, "
              f"max {c['max']:+.2e} ({c['n']} plans both solve)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--synthetic", type=int, default=27, help="synthetic true boxes")
    ap.add_argument("--repeat", type=int, default=5, help="whole-plan repetitions")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="3 problems, 9 boxes, 2 repeats")
    ap.add_argument("--out", default=str(ROOT / "benchmarks/results/grasp_qp.json"))
    args = ap.parse_args()
    robot = load_robot()
    paths = sorted(glob.glob(str(ROOT / "problems/*.toml")))
    n_syn, repeat = args.synthetic, args.repeat
    if args.quick:
        paths, n_syn, repeat = paths[:3], 9, 2
    cases = problem_cases(robot, paths) + synthetic_cases(n_syn, args.seed)
    for _, case in cases:           # compile the NLP and warm the caches outside the timing
        plan_case(robot, case, "proxqp")
        break
    replays = record(robot, cases)
    s = summary({d: replay(v) for d, v in replays.items()}, whole_plans(robot, cases, repeat))
    s["setup"] = {"problems": [Path(p).name for p in paths], "synthetic": n_syn,
                  "repeat": repeat, "seed": args.seed, "machine": platform.platform(),
                  "python": platform.python_version()}
    print_tables(s)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(s, indent=1))
    print(f"\nwrote {args.out}")


if __name__ == "__main__":
    main()
