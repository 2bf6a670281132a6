"""Clear a cluttered table into a bin in MuJoCo: the clutter-aware pick, the same planner blind
to the neighbours, and the thesis' strategy, on the same scenes.

Each scene holds 3-6 catalogue objects within the arm's reach, the first two touching end to
end; every third a stack, every other one seen with more of the floor in view; the head's
simulated Kinect sees it anew after every round. Graded from MuJoCo, outside the planner:
objects that end in the bin, against what the clear report says it placed (per round: a
round reported placed in which nothing arrived in the bin, or one in which something arrived
that the report does not say placed), picks that move a neighbour > 2 cm or topple it,
rounds in which the arm touches anything but the object it takes, objects knocked off the
table, wall-clock and simulated time, and the rounds that placed nothing by cause. Prints the
per-scene and total table and a paired t-test across scenes of the cleared fractions; writes
benchmarks/results/sim_clear.json.

The "clutter" column is the default pick: the grasp and the motion keep clear of the other
objects and of the points no object explains; "blind" sees only the table and the target
(pick(avoid_obstacles=False)); "thesis" is plan_thesis, blind too.

    PYTHONPATH=src python benchmarks/sim_clear.py [--scenes 30] [--workers 2] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from optgrasp.parallel import run_trials
from optgrasp.sim.clear_trial import (
    CLEAR_STRATEGIES,
    ClearRunner,
    cleared_table,
    draw_scene,
    run_one,
)
from optgrasp.sim.experiment import paired_test

RESULTS = Path(__file__).resolve().parent / "results"
COUNTS = ("cleared", "placed", "false_placed", "unreported", "objects", "disturbing_picks",
          "contact_rounds", "off_table", "rounds")
#: a round's loss cause: by its outcome, else the first of CAUSES found in its reason
OUTCOME_CAUSES = {"dropped": "dropped on the way", "missed": "not held",
                  "execution_failed": "arm failed"}
CAUSES = (("place occupied", "no free spot in the bin"),
          ("no in-limit arm configuration", "no in-limit configuration"),
          ("blocked by object", "grasp blocked by a neighbour"),
          ("pose is missed", "grasp/pre-grasp/lift pose missed"),
          ("trajectory_invalid", "no collision-free pick motion"),
          ("gripper_failed", "fingers blocked"), ("too wide", "too wide"),
          ("place unreachable", "no reachable place"), ("place collision", "no clear place"),
          ("carry", "no carry motion"), ("IK", "IK failed"))


def _pct(a, q: float) -> float:
    a = np.asarray(a, float)
    return float(np.percentile(a, q)) if a.size else float("nan")


def _row(label: str, rs) -> str:
    return (f"{label:<15}" + "".join(f" {sum(getattr(r, c) for r in rs):>8d}" for c in COUNTS)
            + f" {_pct([r.wall_s for r in rs], 50):>8.1f} {_pct([r.wall_s for r in rs], 95):>8.1f}")


def cause(rd: dict) -> str:
    """The loss cause of a round that did not place its object (:data:`OUTCOME_CAUSES`,
    :data:`CAUSES`)."""
    if rd["outcome"] in OUTCOME_CAUSES:
        return OUTCOME_CAUSES[rd["outcome"]]
    return next((label for key, label in CAUSES if key in rd["reason"]), rd["outcome"])


def causes(rs) -> dict[str, int]:
    """Rounds per loss cause, most first."""
    out: dict[str, int] = {}
    for r in rs:
        for rd in r.rounds_detail:
            if rd["outcome"] != "placed":
                out[cause(rd)] = out.get(cause(rd), 0) + 1
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def print_tables(results, strategies, specs) -> dict:
    head = f"{'scene':<15}" + "".join(f" {c[:8]:>8}" for c in COUNTS) + f" {'wall med':>8} " \
           f"{'wall p95':>8}"
    totals = {}
    for s in strategies:
        rs = [r for r in results if r.strategy == s]
        print(f"\n{s}:\n{head}\n{'-' * len(head)}")
        for spec in specs:
            one = [r for r in rs if r.scene == spec.index]
            tags = "+".join(t for t, on in (("stack", spec.stack), ("floor", spec.floor)) if on)
            print(_row(f"{spec.index:>3} {tags}", one))
        print(_row("total", rs))
        lost = causes(rs)
        print("rounds that placed nothing, by cause: "
              + "; ".join(f"{k} {v}" for k, v in lost.items()))
        totals[s] = {c: int(sum(getattr(r, c) for r in rs)) for c in COUNTS}
        totals[s]["causes"] = lost
        totals[s] |= {"wall_median_s": _pct([r.wall_s for r in rs], 50),
                      "wall_p95_s": _pct([r.wall_s for r in rs], 95),
                      "sim_median_s": _pct([r.sim_s for r in rs], 50),
                      "states": {st: sum(r.state == st for r in rs)
                                 for st in sorted({r.state for r in rs})}}
    return totals


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=30, help="number of scenes (default 30)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rounds", type=int, default=10, help="most objects tried per scene")
    ap.add_argument("--workers", type=int, default=None, help="local worker processes")
    ap.add_argument("--out", type=Path, default=None, help="JSON path")
    args = ap.parse_args()
    if args.scenes < 1:
        ap.error(f"--scenes must be >= 1, got {args.scenes}")
    out = args.out or RESULTS / "sim_clear.json"
    rng = np.random.default_rng(args.seed)
    specs = [draw_scene(i, rng) for i in range(args.scenes)]
    runnable = list(CLEAR_STRATEGIES)
    items = [(spec, s) for spec in specs for s in runnable]
    t0 = time.perf_counter()
    results = run_trials(run_one, items, ClearRunner(max_rounds=args.rounds),
                         workers=args.workers, progress=True, description="scenes")
    wall = time.perf_counter() - t0
    print(f"\nClearing {len(specs)} MuJoCo tables ({sum(len(s.objects) for s in specs)} objects; "
          f"{sum(s.stack for s in specs)} with a stack, {sum(s.floor for s in specs)} with the "
          f"floor in view) into a bin; {wall:.0f} s wall clock on {args.workers or 1} "
          "process(es). Graded in MuJoCo: cleared = in the bin at the end; placed = what the "
          "clear report says it placed, false_pl = rounds reported placed in which nothing "
          "arrived in the bin, unreport = rounds in which something arrived that the report "
          "does not say placed; disturbing = picks that moved a neighbour > 2 cm or toppled "
          "it; contact = rounds in which the arm touched anything but its target.")
    totals = print_tables(results, runnable, specs)
    table = cleared_table(results)
    tests = []
    if len(runnable) >= 2 and len(specs) >= 2:
        print("\nPaired t-test across scenes (fraction of each scene's objects cleared):")
        for i, a in enumerate(runnable):
            for b in runnable[i + 1:]:
                t = paired_test(table, a, b)
                tests.append(asdict(t))
                print(f"  {a:>8} vs {b:<8} t = {t.t:8.4f}  p = {t.p:.3g}  ({t.objects} scenes)")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({
        "scenes": args.scenes, "seed": args.seed, "rounds": args.rounds, "wall_s": wall,
        "workers": args.workers, "strategies": runnable,
        "totals": totals, "t_tests": tests,
        "specs": [{"index": s.index, "head": s.head, "stack": s.stack, "floor": s.floor,
                   "objects": [asdict(o) for o in s.objects]} for s in specs],
        "results": [asdict(r) for r in results],
    }, indent=1, default=str))
    print(f"\nwrote {out}")


if __name__ == "__main__":
    main()
