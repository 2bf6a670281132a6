"""The thesis' grasp experiment (7 objects x 10 trials) in MuJoCo, three strategies side by side.

Every strategy sees the same random placements and depth-noise seeds. Prints
the per-object success table next to the thesis' real-robot numbers (its
Table 6.6), the mean success rates, paired t-tests across objects (Table 6.7),
the failure causes, and the median / p95 times per trial; writes every trial
to JSON and a bar chart like the thesis' Figure 6.24.

The trials run on ``--workers N`` local processes or a Ray cluster (``--ray
ADDRESS``); the outcomes do not depend on either (the measured times do).

    PYTHONPATH=src python benchmarks/sim_pick.py [--trials 10] [--quick] [--workers N] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from dataclasses import asdict
from pathlib import Path

import numpy as np

from optgrasp.perception.synthetic import CATALOGUE
from optgrasp.robot import load_robot
from optgrasp.sim.experiment import (
    REGION,
    THESIS_SUCCESSES,
    mean_rate,
    paired_test,
    run_experiment,
    success_table,
)
from optgrasp.sim.plan import STRATEGIES, tuned_options

RESULTS = Path(__file__).resolve().parent / "results"
LABELS = {"position_only": "position only", "thesis": "thesis orientation",
          "optimised": "optimised planner", "tuned": "optimised, tuned"}
#: the three strategies of the experiment, then the optimised planner with tuned_options()
COLUMNS = STRATEGIES + ("tuned",)
COLOURS = ("tab:red", "tab:blue", "tab:green", "tab:olive")


def _pct(a: np.ndarray, q: float) -> float:
    return float(np.percentile(a, q)) if a.size else float("nan")


def chart(table, path: Path, trials: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    objects = list(CATALOGUE)
    x = np.arange(len(objects))
    fig, ax = plt.subplots(figsize=(11, 4.5))
    w = 0.14
    for i, (s, lab) in enumerate((("position_only", "thesis robot: without orientation"),
                                  ("thesis", "thesis robot: with orientation"))):
        ax.bar(x + (i - 2) * w, [THESIS_SUCCESSES[s][o] * 10 for o in objects], w,
               label=lab, fill=False, hatch="//" if i == 0 else "xx",
               edgecolor=("tab:red", "tab:blue")[i])
    for i, s in enumerate(COLUMNS):
        ax.bar(x + i * w, [100 * table[s][o][0] / table[s][o][1] for o in objects], w,
               label=f"simulation: {LABELS[s]}", color=COLOURS[i])
    ax.set_xticks(x + w, objects, rotation=15)
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(0, 105)
    ax.set_title(f"Grasp success per object ({trials} trials each; "
                 "simulation vs the thesis' robot)")
    ax.legend(fontsize=8, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.18))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _where(args) -> str:
    if args.ray:
        return f"Ray ({args.ray}, {args.workers or 'all'} workers)"
    return f"{args.workers or 1} process(es)"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=10, help="placements per object")
    ap.add_argument("--quick", action="store_true", help="2 placements per object")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None, help="JSON path")
    ap.add_argument("--chart", type=Path, default=None, help="PNG path")
    ap.add_argument("--workers", type=int, default=None,
                    help="local worker processes for the trials")
    ap.add_argument("--ray", metavar="ADDRESS", default=None,
                    help='run the trials on a Ray cluster ("local" starts one on this machine)')
    args = ap.parse_args()
    trials = 2 if args.quick else args.trials
    suffix = "_quick" if args.quick else ""
    out = args.out or RESULTS / f"sim_pick{suffix}.json"
    png = args.chart or out.with_suffix(".png")

    robot = load_robot()
    t0 = time.perf_counter()
    results = run_experiment(robot, trials=trials, seed=args.seed,
                             columns={"tuned": tuned_options()}, workers=args.workers,
                             ray_address=args.ray, progress=True)
    wall = time.perf_counter() - t0
    table = success_table(results)

    print(f"\nGrasp trials in MuJoCo: {len(CATALOGUE)} objects x {trials} placements "
          f"(x in {REGION[0]} m, y in {REGION[1]} m, yaw uniform), same placements for "
          f"every strategy; {wall:.0f} s wall clock on {_where(args)}; 'optimised, tuned' = "
          f"pick(weights=GraspWeights(centring=1.0))\n")
    head = (f"{'object':<16}| {'thesis w/o':>10} {'thesis with':>11} |"
            + "".join(f" {LABELS[s]:>18}" for s in COLUMNS))
    print(head)
    print("-" * len(head))
    for o in CATALOGUE:
        row = "".join(f" {table[s][o][0]:>8d} / {table[s][o][1]:<7d}" for s in COLUMNS)
        print(f"{o:<16}| {THESIS_SUCCESSES['position_only'][o]:>7d}/10 "
              f"{THESIS_SUCCESSES['thesis'][o]:>8d}/10 |{row}")
    thesis_rows = {s: {o: (k, 10) for o, k in r.items()} for s, r in THESIS_SUCCESSES.items()}
    means = {s: mean_rate(table[s]) for s in COLUMNS}
    print(f"{'mean success':<16}| {100 * mean_rate(thesis_rows['position_only']):>9.1f}% "
          f"{100 * mean_rate(thesis_rows['thesis']):>10.1f}% |"
          + "".join(f" {100 * means[s]:>17.1f}%" for s in COLUMNS))

    from optgrasp.grasp.gripper import Gripper
    from optgrasp.grasp.target import width_sigma

    g = Gripper()
    usable = g.widest(g.side_floor(width_sigma(None)))
    wide = [o for o, m in CATALOGUE.items() if min(m.size[:2]) > usable]
    print(f"\nno parallel grasp exists for (narrowest side on the table > the usable opening "
          f"{1000 * usable:.0f} mm of the assumed gripper): {', '.join(wide) or 'none'}; "
          f"best possible mean {100 * (1 - len(wide) / len(CATALOGUE)):.1f}%")

    print("\nPaired t-tests across objects (per-object success rates):")
    tests = [paired_test(thesis_rows, "position_only", "thesis")]
    tests += [paired_test(table, a, b) for a, b in (("position_only", "thesis"),
                                                    ("thesis", "optimised"),
                                                    ("position_only", "optimised"),
                                                    ("thesis", "tuned"))]
    for i, t in enumerate(tests):
        where = "thesis robot" if i == 0 else "simulation  "
        print(f"  {where} {LABELS[t.a]:>18} vs {LABELS[t.b]:<18} t = {t.t:8.4f}  p = {t.p:.3g}")

    print("\nOutcomes per strategy:")
    for s in COLUMNS:
        c = Counter(r.status for r in results if r.strategy == s)
        print(f"  {LABELS[s]:<18} " + ", ".join(f"{k} {v}" for k, v in sorted(c.items())))

    print(f"\n{'strategy':<18} {'plan med':>9} {'plan p95':>9} {'physics med':>12} "
          f"{'physics p95':>12} {'sim s med':>10}  (wall-clock s per trial; sim s = simulated)")
    timing = {}
    for s in COLUMNS:
        rs = [r for r in results if r.strategy == s]
        plan = np.array([r.plan_time_s for r in rs])
        phys = np.array([r.physics_time_s for r in rs if r.sim_time_s > 0])
        simt = np.array([r.sim_time_s for r in rs if r.sim_time_s > 0])
        timing[s] = {"plan_median_s": _pct(plan, 50), "plan_p95_s": _pct(plan, 95),
                     "physics_median_s": _pct(phys, 50), "physics_p95_s": _pct(phys, 95),
                     "simulated_median_s": _pct(simt, 50)}
        print(f"{LABELS[s]:<18} {timing[s]['plan_median_s']:>9.3f} {timing[s]['plan_p95_s']:>9.3f} "
              f"{timing[s]['physics_median_s']:>12.3f} {timing[s]['physics_p95_s']:>12.3f} "
              f"{timing[s]['simulated_median_s']:>10.1f}")

    out.parent.mkdir(parents=True, exist_ok=True)
    chart(table, png, trials)
    out.write_text(json.dumps({
        "objects": list(CATALOGUE), "trials": trials, "seed": args.seed, "region": REGION,
        "wall_s": wall, "workers": args.workers, "ray": args.ray,
        "table": {s: {o: list(v) for o, v in r.items()} for s, r in table.items()},
        "mean_success": means, "thesis_successes": THESIS_SUCCESSES,
        "t_tests": [asdict(t) | {"data": "thesis robot" if i == 0 else "simulation"}
                    for i, t in enumerate(tests)],
        "ungraspable_by_size": wide, "timing": timing, "results": [asdict(r) for r in results],
    }, indent=1))
    print(f"\nwrote {out} and {png}")


if __name__ == "__main__":
    main()
