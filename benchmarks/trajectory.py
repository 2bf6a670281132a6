"""Pick trajectories: ruckig (time-optimal, jerk-limited) against two baselines, side by side.

Random side grasps of boxes on a table in front of Justina's right arm (the
tabletop region of the design: x 0.30-0.45 m, y -0.35 to -0.10 m, table top at
0.75 m), joint configurations from the geometric IK; each pick is home ->
pre-grasp -> grasp -> close -> lift -> retreat. Reported: planning time of the
ruckig part (all segments; budget <= 1 ms), of the whole ``plan_motion`` call
without a scene, of the sampled collision checks (table plane + object box),
of sampling at 100 Hz, and the pick durations of

* ``ruckig``: ``plan_motion`` with the default limits;
* ``quintic``: the minimum-jerk quintic per segment, synchronised and time-scaled
  to the same velocity, acceleration and jerk limits (smooth, not time-optimal);
* ``thesis``: the source work's joint goals sent straight to the servos, each
  joint at the same velocity limit with no acceleration or jerk limit (a lower
  bound on the duration; infinite acceleration at every start and stop).

Then the route search (``benchmarks/routes.py``): ``find_route`` with OMPL
against the hand-written RRT-Connect baseline on the same problems and seeds
(the test scene of ``tests/motion/test_route.py`` and random start/goal pairs
around a table and an object box): success (the search's and an independent
pinocchio + coal check's), median and p95 time, path length.

    PYTHONPATH=src python benchmarks/trajectory.py [--quick] [--routes N] [--no-picks]
        [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from optgrasp.ik.solve import solve_ik
from optgrasp.motion import MotionSettings, plan_motion
from optgrasp.robot import load_robot

sys.path.insert(0, str(Path(__file__).resolve().parent))  # routes.py and baselines/ beside it
import routes  # noqa: E402

TABLE_Z = 0.75
HOME = [0.25, -0.25, 0.90]
PRE_BACK, LIFT_UP = 0.10, 0.08
GRASP_MIN_HEIGHT = 0.05  # m above the table


def side_pose(p) -> np.ndarray:
    """Tool pose approaching along +x (base), closing along +y."""
    T = np.eye(4)
    z, y = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    T[:3, :3] = np.column_stack([np.cross(y, z), y, z])
    T[:3, 3] = p
    return T


def make_picks(robot, n: int, rng: np.random.Generator) -> tuple[np.ndarray, list]:
    """``n`` reachable picks: (plan, object box) with the home configuration."""
    home = solve_ik(robot, side_pose(HOME)).q
    picks, tries = [], 0
    while len(picks) < n and tries < 20 * n:
        tries += 1
        h = rng.uniform(0.06, 0.20)
        centre = np.array([rng.uniform(0.30, 0.45), rng.uniform(-0.35, -0.10), TABLE_Z + h / 2])
        # grasp at mid height, but high enough for the wrist servo to clear the table
        g = centre + [0, 0, max(0.0, GRASP_MIN_HEIGHT - h / 2)]
        grasp = solve_ik(robot, side_pose(g))
        if not grasp.success:
            continue
        # the other poses from the grasp's solution: the nearby IK branch
        qs = [grasp.q]
        for p in (g - [PRE_BACK, 0, 0], g + [0, 0, LIFT_UP], g + [-PRE_BACK, 0, LIFT_UP]):
            res = solve_ik(robot, side_pose(p), method="qp", seed=grasp.q)
            if not res.success:
                break
            qs.append(res.q)
        if len(qs) < 4:
            continue
        F = np.eye(4)
        F[:3, 3] = centre
        plan = SimpleNamespace(success=True, q_pregrasp=qs[1], q=qs[0], q_lift=qs[2],
                               q_retreat=qs[3])
        picks.append((plan, (F, np.array([0.06, 0.06, h]))))
    return home, picks


def quintic_time(dq: np.ndarray, v: np.ndarray, a: np.ndarray, j: np.ndarray) -> float:
    """Shortest duration of a synchronised rest-to-rest quintic within the limits."""
    D = np.abs(dq)
    return float(np.max(np.maximum.reduce([15 * D / (8 * v), np.sqrt(10 * D / (np.sqrt(3) * a)),
                                           np.cbrt(60 * D / j)])))


def baseline_durations(robot, q0, plan, settings: MotionSettings) -> tuple[float, float]:
    qs = [q0, plan.q_pregrasp, plan.q, plan.q, plan.q_lift, plan.q_retreat]
    near = [False, True, None, True, False]
    quintic = thesis = 0.0
    for k in range(5):
        if near[k] is None:  # close gripper
            quintic += settings.gripper_time
            thesis += settings.gripper_time
            continue
        v, a, j = settings.limits.resolve(robot.velocity_limit, near=near[k])
        dq = qs[k + 1] - qs[k]
        quintic += quintic_time(dq, v, a, j)
        thesis += float(np.max(np.abs(dq) / v))
    return quintic, thesis


def stats(x) -> dict:
    x = np.asarray(x, dtype=float)
    return {"median": float(np.median(x)), "p95": float(np.percentile(x, 95)),
            "max": float(np.max(x)), "n": int(x.size)}


def parse_args() -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short run (30 picks)")
    ap.add_argument("--picks", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=5, help="timed calls per pick")
    ap.add_argument("--routes", type=int, default=60,
                    help="random route problems (0: no route comparison)")
    ap.add_argument("--route-seeds", type=int, default=10, help="runs of the test scene")
    ap.add_argument("--no-picks", action="store_true", help="route comparison only")
    ap.add_argument("--out", default="benchmarks/results/trajectory.json")
    args = ap.parse_args()
    if args.quick:
        args.routes, args.route_seeds = min(args.routes, 3), min(args.route_seeds, 1)
    return args


def main() -> None:
    args = parse_args()
    robot = load_robot()
    result = {"benchmark": "trajectory", "seed": args.seed, "quick": args.quick}
    if not args.no_picks:
        result.update(pick_benchmark(robot, args))
    if args.routes > 0 or args.route_seeds > 0:
        route_result = routes.compare(robot, args.routes, args.route_seeds, args.seed)
        routes.print_table(route_result)
        result["routes"] = routes.summary(route_result)
    write(Path(args.out), result)


def pick_benchmark(robot, args: argparse.Namespace) -> dict:
    """The pick part: planning and checking times, durations against the baselines."""
    n = 30 if args.quick else args.picks
    rng = np.random.default_rng(args.seed)
    home, picks = make_picks(robot, n, rng)
    settings = MotionSettings()
    table = (np.array([0.0, 0.0, 1.0]), -TABLE_Z)

    for plan, box in picks[:5]:  # warm-up: imports, geometry, first calls
        plan_motion(robot, home, plan, table=table, target=box)

    ruckig_ms, call_ms, check_ms, sample_ms = [], [], [], []
    dur = {"ruckig": [], "quintic": [], "thesis": []}
    status: dict[str, int] = {}
    resolution_mm = []
    max_excess = 0.0
    for plan, box in picks:
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            traj = plan_motion(robot, home, plan)
            call_ms.append((time.perf_counter() - t0) * 1e3)
            ruckig_ms.append(traj.plan_time_s * 1e3)
        checked = plan_motion(robot, home, plan, table=table, target=box)
        check_ms.append(checked.check_time_s * 1e3)
        status[checked.status] = status.get(checked.status, 0) + 1
        resolution_mm.append(1e3 * max(seg.clearance.resolution for seg in checked.segments))
        t0 = time.perf_counter()
        t, q, qd = traj.sample(0.01)
        sample_ms.append((time.perf_counter() - t0) * 1e3)
        for seg in traj.segments:
            inside = (t >= seg.t_start) & (t <= seg.t_end)
            if not seg.is_hold:
                max_excess = max(max_excess, float(np.max(np.abs(qd[inside]) /
                                                          seg.velocity_limit)) - 1.0)
        dur["ruckig"].append(traj.duration)
        quintic, thesis = baseline_durations(robot, home, plan, settings)
        dur["quintic"].append(quintic)
        dur["thesis"].append(thesis)

    timing = {"ruckig part (all segments)": stats(ruckig_ms),
              "plan_motion call, no scene": stats(call_ms),
              "collision checks (table + object)": stats(check_ms),
              "sample at 100 Hz": stats(sample_ms)}
    durations = {k: stats(v) for k, v in dur.items()}
    ratio = {"quintic / ruckig": stats(np.array(dur["quintic"]) / np.array(dur["ruckig"])),
             "thesis / ruckig": stats(np.array(dur["thesis"]) / np.array(dur["ruckig"]))}

    print(f"{len(picks)} random side-grasp picks (5 segments each), seed {args.seed}, "
          f"{args.repeats} timed planning calls per pick")
    print(f"{'time (ms)':36s} {'median':>9s} {'p95':>9s} {'max':>9s}")
    for k, s in timing.items():
        print(f"{k:36s} {s['median']:9.3f} {s['p95']:9.3f} {s['max']:9.3f}")
    print(f"\n{'pick duration (s)':36s} {'median':>9s} {'p95':>9s} {'max':>9s}")
    for k, s in durations.items():
        print(f"{k:36s} {s['median']:9.3f} {s['p95']:9.3f} {s['max']:9.3f}")
    for k, s in ratio.items():
        print(f"{k:36s} {s['median']:9.3f} {s['p95']:9.3f} {s['max']:9.3f}")
    print(f"\nstatus with table plane + object box: {status}")
    res = stats(resolution_mm)
    print(f"collision-check resolution per pick (mm, bound on the dip between samples): "
          f"median {res['median']:.2f}, p95 {res['p95']:.2f}")
    print(f"largest sampled |qd| above its limit: {max_excess:.2e} (relative)")
    print("thesis baseline: unbounded acceleration and jerk; quintic and ruckig: within "
          "the same limits")

    return {
        "picks": len(picks), "repeats": args.repeats,
        "settings": {"velocity_scale": settings.limits.velocity_scale,
                     "acceleration": settings.limits.acceleration,
                     "jerk": settings.limits.jerk, "near_scale": settings.limits.near_scale,
                     "check_step": settings.check_step, "gripper_time": settings.gripper_time},
        "timing_ms": timing, "duration_s": durations, "duration_ratio": ratio,
        "status": status, "check_resolution_mm": res, "max_relative_velocity_excess": max_excess,
    }


def write(out: Path, result: dict) -> None:
    result["machine"] = {"python": sys.version.split()[0], "platform": platform.platform()}
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
