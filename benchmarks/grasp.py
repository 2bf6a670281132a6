"""Grasp selection: the optimising planner against the thesis' and the old Justina strategy.

Synthetic scenes of the thesis' seven objects (assumed sizes of
``perception.CATALOGUE``), 100 each by default, at random positions in the
design's tabletop region (x 0.30-0.45 m, y -0.35 to -0.10 m, table top at
0.75 m) and random yaw; boxes alternate between two resting poses (standing
and lying for the upright ones, flat and on edge for the flat ones; the
cylinder stands). Each scene is rendered as a Kinect cloud from the head
tilted to see the whole region and perceived (``--truth``: the ground-truth
box instead), then planned by

* ``optimised``: ``plan_grasp`` (families, symmetries, one NLP per variant);
* ``thesis``: Algorithm 4 angles at the centroid + geometric IK;
* ``position_only``: the centroid with a fixed forward hand + geometric IK.

Every plan is judged twice against the true box and table: by the oracle of
``benchmarks/oracle.py`` (coal on the URDF's collision primitives and the
tapered open fingers, no planner code: ``pass``) and, for comparison, by the
geometric checks of ``optgrasp.grasp.checks`` (``pass_planner_checks``). A
scene "has a grasp" when the oracle's own search (its sampler around the true
box, TRAC-IK, its checks) finds one or a strategy's plan passes the oracle's
checks. The earlier, planner-space figure is kept beside it as
``grasp_exists_planner_space``: a plan passes ``grasp.checks`` or the sampled
search over the planner's own candidate families (geometric IK) finds one.
Reported per object and overall: pass rates, pass rate on scenes with a grasp,
mean thesis cost of passing plans, planning time (median, p95), and the thesis
cost of ``optimised`` vs ``thesis`` on the scenes both solve.

The planning-time ratio of ``optimised`` to ``thesis`` (median and p95, same
objects, same run) is printed under the table, with the machine's load average at the
start and the end of the run, and the same ratio of the planning thread's CPU time
(``time.thread_time``: on a shared machine, what the planner itself costs while other
processes take turns on the cores). ``thesis`` runs the closed-form IK with the sampled
search over the elbow angle of the thesis' robot, which takes most of its time; each
scene also times it on the compiled (golden) search that ``solve_ik`` runs, after the
three strategies, and the ratio to that is printed too. A scene plans its strategies in
an order rotated from scene to scene (``--order fixed``: always optimised first), so that
the one planned right after perception, on caches the rendering just filled, is each
strategy equally often. ``--workers N`` plans the scenes on N local processes,
``--ray ADDRESS`` on a Ray cluster; the rows (but the measured times) do not depend on
either. Times measured while the workers share the machine's cores are longer than a
serial run's.

    PYTHONPATH=src python benchmarks/grasp.py [--quick] [--truth] [--workers N] [--out PATH]
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import platform
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from oracle import Oracle, object_shape

from optgrasp.grasp import candidates as cand
from optgrasp.grasp.baselines import plan_position_only, plan_thesis
from optgrasp.grasp.checks import check_grasp
from optgrasp.grasp.gripper import JUSTINA_GRIPPER
from optgrasp.grasp.planner import plan_grasp
from optgrasp.grasp.settings import PlannerSettings
from optgrasp.grasp.target import box_target
from optgrasp.ik.cost import CostWeights
from optgrasp.ik.solve import get_solver
from optgrasp.parallel import run_trials
from optgrasp.perception import perceive
from optgrasp.perception.synthetic import CATALOGUE, SceneObject, head_camera_pose, make_scene
from optgrasp.robot import load_robot

TABLE_Z = 0.75
REGION = ((0.30, 0.45), (-0.35, -0.10))
#: head tilt (rad) at which the Kinect sees the whole region, long objects included (at
#: the default 0.85 the image's bottom edge cuts objects nearer than x = 0.23 m)
HEAD_TILT = 1.0
STRATEGIES = ("optimised", "thesis", "position_only")


def resting_poses(name: str) -> list[tuple[str, tuple[float, float, float]]]:
    """(label, size) of the resting poses used for ``name``."""
    m = CATALOGUE[name]
    if m.shape == "cylinder":
        return [("standing", m.size)]
    L, M, S = sorted(m.size, reverse=True)
    if m.size[2] == S:                      # flat: lying on its largest face, or on edge
        return [("flat", (L, M, S)), ("on edge", (L, S, M))]
    return [("standing", m.size), ("lying", (L, M, S))]


def make_scenes(n_per_object: int, rng: np.random.Generator) -> list[SceneObject]:
    scenes = []
    for name in CATALOGUE:
        poses = resting_poses(name)
        for k in range(n_per_object):
            label, size = poses[k % len(poses)]
            x, y = rng.uniform(*REGION[0]), rng.uniform(*REGION[1])
            yaw = rng.uniform(0.0, math.pi)
            scenes.append(SceneObject(f"{name}|{label}", CATALOGUE[name].shape, size, x, y, yaw))
    return scenes


def truth_object(o: SceneObject):
    """A DetectedObject-like view of the true box (points on its top face for the count)."""
    T = o.pose(TABLE_Z)
    size = np.asarray(o.size)
    u = np.linspace(-0.5, 0.5, 8)
    top = np.array([[a * size[0], b * size[1], size[2] / 2] for a in u for b in u])
    pts = top @ T[:3, :3].T + T[:3, 3]
    axes = (T[:3, :3] * (size / math.sqrt(12.0))).T
    return SimpleNamespace(frame=T, extents=size, points=pts, shape=o.shape,
                           radius=size[0] / 2 if o.shape == "cylinder" else 0.0,
                           centroid=T[:3, 3].copy(), axes=axes, height=size[2]), None


def perceived_object(o: SceneObject, seed: int):
    syn = make_scene([o], camera_pose=head_camera_pose(0.0, HEAD_TILT), rng=seed)
    scene = perceive(syn.cloud)
    if not scene.objects:
        return None, scene
    true_c = o.pose(TABLE_Z)[:3, 3]
    best = min(scene.objects, key=lambda d: float(np.linalg.norm(d.box_centre - true_c)))
    return best, scene


def planner_space_search(robot, o: SceneObject, settings: PlannerSettings) -> bool:
    """Sampled search over the planner's own candidate families for a grasp passing
    ``grasp.checks`` (true box, closed-form IK): the earlier, planner-space definition."""
    T = o.pose(TABLE_Z)
    target = box_target(T, o.size, o.shape, TABLE_Z)
    vs, _ = cand.variants(target, JUSTINA_GRIPPER, settings.families, settings.max_tilt,
                          settings.yaw_tolerance, settings.cylinder_sectors)   # no margin
    geo = get_solver(robot, "geometric")
    near = CostWeights(seed_weight=10.0)
    for v in vs:
        grids = [np.linspace(v.lower[i], v.upper[i], k) for i, k in enumerate((3, 5, 3, 4))]
        for theta in itertools.product(*grids):
            G = cand.grasp_pose(target, v.family, theta, v.flipped)
            res = geo.solve(G, validate=False)
            if not res.success:
                continue
            P, L = G.copy(), G.copy()
            P[:3, 3] -= settings.backoff(v) * G[:3, 2]
            L[:3, 3] += settings.lift_height * T[:3, 2]
            rp, rl = geo.solve(P, res.q, near, validate=False), geo.solve(L, res.q, near,
                                                                           validate=False)
            if not (rp.success and rl.success):
                continue
            if max(np.max(np.abs(rp.q - res.q)), np.max(np.abs(rl.q - res.q))) > \
                    settings.max_posture_change:
                continue
            plan = SimpleNamespace(success=True, grasp_pose=robot.fk(res.q),
                                   pregrasp_pose=robot.fk(rp.q), q=res.q, q_pregrasp=rp.q,
                                   q_lift=rl.q)
            if check_grasp(robot, plan, T, o.size, JUSTINA_GRIPPER, shape=o.shape).ok:
                return True
    return False


class SceneRunner:
    """What every scene of a run shares: the robot, the planner's settings and the options;
    the first scene a process plans compiles (or loads) the NLP outside the timings."""

    def __init__(self, settings: PlannerSettings, truth: bool, oracle: bool, seed: int,
                 order: str = "rotate"):
        self.settings, self.truth, self.oracle, self.seed = settings, truth, oracle, seed
        self.order = order
        self.robot = self.referee = None

    def __getstate__(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k not in ("robot", "referee")}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state, robot=None, referee=None)

    def ready(self):
        if self.robot is None:
            self.robot = load_robot()
            self.referee = Oracle(self.robot, seed=self.seed)
            warm = truth_object(make_scenes(1, np.random.default_rng(0))[0])[0]
            plan_grasp(self.robot, warm, settings=self.settings)
        return self.robot


def strategy_order(i: int, order: str) -> tuple[str, ...]:
    """The strategies in the order scene ``i`` plans them: ``"fixed"`` always
    :data:`STRATEGIES`; ``"rotate"`` starts scene i with strategy i mod 3, so that the one
    planned right after perception (on caches the rendering and perception just filled,
    and in a process the scheduler has just seen busy) is each strategy equally often."""
    if order == "fixed":
        return STRATEGIES
    k = i % len(STRATEGIES)
    return STRATEGIES[k:] + STRATEGIES[:k]


def scene_row(runner: SceneRunner, item: tuple[int, SceneObject]) -> dict:
    """Scene ``i``'s row: perception (seed + i), each strategy's plan and its checks, and
    whether a grasp exists."""
    i, o = item
    robot, settings = runner.ready(), runner.settings
    obj, scene = truth_object(o) if runner.truth else perceived_object(o, runner.seed + i)
    row = {"object": o.name.split("|")[0], "pose": o.name.split("|")[1], "x": o.x, "y": o.y,
           "yaw": o.yaw, "perceived": obj is not None}
    T = o.pose(TABLE_Z)
    true_obj = object_shape(T, o.size, o.shape)
    for s in strategy_order(i, runner.order):
        if obj is None:
            row[s] = {"ok": False, "failed": ["perception"], "ok_planner_checks": False,
                      "failed_planner_checks": ["perception"], "cost": None, "time": None,
                      "cpu": None}
            continue
        fn = {"optimised": plan_grasp, "thesis": plan_thesis,
              "position_only": plan_position_only}[s]
        cpu0 = time.thread_time()
        plan = fn(robot, obj, scene, settings=settings)
        cpu = time.thread_time() - cpu0
        ck = check_grasp(robot, plan, T, o.size, JUSTINA_GRIPPER, shape=o.shape)
        failed = (runner.referee.check_configurations(plan.q, plan.q_pregrasp, plan.q_lift,
                                                      true_obj, TABLE_Z)
                  if plan.success else ["planned"])
        row[s] = {"ok": not failed, "failed": failed, "ok_planner_checks": ck.ok,
                  "failed_planner_checks": list(ck.failed), "time": plan.time_s, "cpu": cpu,
                  "cost": plan.thesis_cost if plan.success else None,
                  "family": plan.family, "reasons": plan.reasons}
    if obj is not None:     # timing only: the thesis strategy on the compiled IK search
        cpu0 = time.thread_time()
        plan = plan_thesis(robot, obj, scene, settings=settings, ik_search="golden")
        row["thesis_golden"] = {"time": plan.time_s, "cpu": time.thread_time() - cpu0,
                                "success": plan.success}
    exists = any(row[s]["ok_planner_checks"] for s in STRATEGIES)
    if not exists and runner.oracle:
        exists = planner_space_search(robot, o, settings)
    row["grasp_exists_planner_space"] = exists
    found = runner.referee.search(T, o.size, o.shape, TABLE_Z)
    row["oracle"] = {"found": found.found, "ik_calls": found.ik_calls,
                     "candidates": found.candidates}
    row["grasp_exists"] = found.found or any(row[s]["ok"] for s in STRATEGIES)
    return row


def run(args) -> dict:
    rng = np.random.default_rng(args.seed)
    settings = PlannerSettings() if args.object_margin is None else \
        PlannerSettings(object_margin=args.object_margin)
    scenes = make_scenes(args.per_object, rng)
    if args.only:
        keep = {n.strip() for n in args.only.split(",")}
        scenes = [s for s in scenes if s.name.split("|")[0] in keep]
    runner = SceneRunner(settings, args.truth, not args.no_oracle, args.seed, args.order)
    if args.workers in (None, 1) and args.ray is None:
        runner.ready()                # compile / load the NLP before the clock starts
    t_start = time.perf_counter()
    rows = run_trials(scene_row, list(enumerate(scenes)), runner, workers=args.workers,
                      ray_address=args.ray, progress=not args.verbose, description="scenes")
    if args.verbose:
        for i, (o, row) in enumerate(zip(scenes, rows, strict=True)):
            print(i, o.name, {s: row[s]["ok"] for s in STRATEGIES}, row["grasp_exists"])
    return {"rows": rows, "wall_s": time.perf_counter() - t_start}


def summarise(rows: list[dict]) -> dict:
    groups = {name: [r for r in rows if r["object"] == name] for name in CATALOGUE}
    groups["all"] = rows
    out = {}
    for g, rs in groups.items():
        if not rs:
            continue
        ex = [r for r in rs if r["grasp_exists"]]
        ex_p = [r for r in rs if r["grasp_exists_planner_space"]]
        entry = {"scenes": len(rs), "grasp_exists": len(ex),
                 "grasp_exists_planner_space": len(ex_p),
                 "oracle_found": sum(r["oracle"]["found"] for r in rs),
                 "perceived": sum(r["perceived"] for r in rs)}
        for s in STRATEGIES:
            ok = [r for r in rs if r[s]["ok"]]
            times = [r[s]["time"] for r in rs if r[s]["time"] is not None]
            entry[s] = {
                "pass": len(ok) / len(rs),
                "pass_where_exists": (sum(r[s]["ok"] for r in ex) / len(ex)) if ex else None,
                "pass_planner_checks": sum(r[s]["ok_planner_checks"] for r in rs) / len(rs),
                "pass_planner_checks_where_exists_planner_space":
                    (sum(r[s]["ok_planner_checks"] for r in ex_p) / len(ex_p)) if ex_p else None,
                "mean_cost": float(np.mean([r[s]["cost"] for r in ok])) if ok else None,
                "time_median_ms": 1e3 * float(np.median(times)) if times else None,
                "time_p95_ms": 1e3 * float(np.percentile(times, 95)) if times else None,
            }
        for s in STRATEGIES:
            t_ex = [r[s]["time"] for r in ex if r[s]["time"] is not None]
            entry[s]["time_median_ms_where_exists"] = 1e3 * float(np.median(t_ex)) if t_ex else None
            entry[s]["time_p95_ms_where_exists"] = (1e3 * float(np.percentile(t_ex, 95))
                                                    if t_ex else None)
        o_ms, t_ms = entry["optimised"], entry["thesis"]
        entry["cpu_ratio_to_thesis"] = _cpu_ratio(rs)
        entry["ratio_to_thesis_golden_ik"] = _golden_ratio(rs)
        entry["time_ratio_to_thesis"] = {
            "median": (o_ms["time_median_ms"] / t_ms["time_median_ms"]
                       if o_ms["time_median_ms"] and t_ms["time_median_ms"] else None),
            "p95": (o_ms["time_p95_ms"] / t_ms["time_p95_ms"]
                    if o_ms["time_p95_ms"] and t_ms["time_p95_ms"] else None)}
        both = [r for r in rs if r["optimised"]["ok"] and r["thesis"]["ok"]]
        entry["vs_thesis"] = {
            "both_solved": len(both),
            "optimised_cost": (float(np.mean([r["optimised"]["cost"] for r in both]))
                               if both else None),
            "thesis_cost": float(np.mean([r["thesis"]["cost"] for r in both])) if both else None,
            "optimised_not_dearer": sum(r["optimised"]["cost"] <= r["thesis"]["cost"] + 1e-9
                                        for r in both),
        }
        out[g] = entry
    return out


def _cpu_ratio(rows: list[dict]) -> dict:
    """Median and p95 of the planning thread's CPU time, optimised over thesis (rows of a
    run from before the CPU time was recorded: None)."""
    out = {}
    t = {s: [r[s].get("cpu") for r in rows if r[s].get("cpu") is not None] for s in
         ("optimised", "thesis")}
    for name, f in (("median", np.median), ("p95", lambda v: np.percentile(v, 95))):
        ok = all(t.values()) and f(t["thesis"]) > 0
        out[name] = float(f(t["optimised"]) / f(t["thesis"])) if ok else None
    return out


def _golden_ratio(rows: list[dict]) -> dict | None:
    """Median and p95 of optimised's wall and CPU time over the thesis strategy's with the
    compiled (golden) IK search, on the scenes timed both ways (None for earlier runs)."""
    rs = [r for r in rows if "thesis_golden" in r and r["optimised"]["time"] is not None]
    if not rs:
        return None
    out = {"success": sum(r["thesis_golden"]["success"] for r in rs) / len(rs)}
    for key in ("time", "cpu"):
        a = np.array([r["optimised"][key] for r in rs], float)
        b = np.array([r["thesis_golden"][key] for r in rs], float)
        out[key] = {"median": float(np.median(a) / np.median(b)),
                    "p95": float(np.percentile(a, 95) / np.percentile(b, 95)),
                    "thesis_golden_median_ms": 1e3 * float(np.median(b))}
    return out


def _f(v, fmt):
    return "-" if v is None else format(v, fmt)


def print_table(summary: dict, mode: str) -> None:
    print(f"\ngrasp selection on synthetic scenes, planning on {mode}; exist / pass / ex% = "
          "the oracle's coal checks on the true box (benchmarks/oracle.py); "
          "[exP / pP / exP%] = planner-space existence and grasp.checks, for comparison")
    head = f"{'object':16s} {'n':>4s} {'exist':>5s} {'exP':>4s} " + " ".join(
        f"{s[:13]:>13s} {'ex%':>5s} {'pP':>5s} {'exP%':>5s} {'cost':>5s} {'med ms':>7s} "
        f"{'p95 ms':>7s}" for s in STRATEGIES)
    print(head)
    print("-" * len(head))
    for g, e in summary.items():
        cells = []
        for s in STRATEGIES:
            d = e[s]
            pe, ppe = d["pass_where_exists"], d["pass_planner_checks_where_exists_planner_space"]
            cells.append(f"{100 * d['pass']:12.1f}% {_f(pe and 100 * pe, '5.1f')} "
                         f"{100 * d['pass_planner_checks']:5.1f} {_f(ppe and 100 * ppe, '5.1f')} "
                         f"{_f(d['mean_cost'], '5.2f')} {_f(d['time_median_ms'], '7.2f')} "
                         f"{_f(d['time_p95_ms'], '7.2f')}")
        print(f"{g:16s} {e['scenes']:4d} {e['grasp_exists']:5d} "
              f"{e['grasp_exists_planner_space']:4d} " + " ".join(cells))
    e = summary["all"]
    r = e["time_ratio_to_thesis"]
    print(f"\nplanning time of optimised / thesis on the same objects: median "
          f"{_f(r['median'], '.2f')}x, p95 {_f(r['p95'], '.2f')}x (target <= 2x / <= 5x)")
    c = e.get("cpu_ratio_to_thesis", {})
    print(f"\nCPU time of the planning thread, optimised / thesis (less sensitive to other "
          f"processes on the machine than these wall-clock times): median "
          f"{_f(c.get('median'), '.2f')}x, p95 {_f(c.get('p95'), '.2f')}x")
    g = e.get("ratio_to_thesis_golden_ik")
    if g:
        print(f"\nthe same against the thesis strategy on the compiled (golden) IK search "
              f"(median {g['time']['thesis_golden_median_ms']:.2f} ms, plans "
              f"{100 * g['success']:.1f} % of the scenes): wall median "
              f"{g['time']['median']:.2f}x / p95 {g['time']['p95']:.2f}x, CPU median "
              f"{g['cpu']['median']:.2f}x / p95 {g['cpu']['p95']:.2f}x")
    print("\nplanning time on the scenes that have a grasp (ms): " + ", ".join(
        f"{s} median {_f(e[s]['time_median_ms_where_exists'], '.2f')} / p95 "
        f"{_f(e[s]['time_p95_ms_where_exists'], '.2f')}" for s in STRATEGIES))
    print("\nthesis cost on the scenes both optimised and thesis solve:")
    print(f"{'object':16s} {'both':>5s} {'optimised':>10s} {'thesis':>8s} {'opt <= thesis':>14s}")
    for g, e in summary.items():
        v = e["vs_thesis"]
        print(f"{g:16s} {v['both_solved']:5d} {_f(v['optimised_cost'], '10.3f')} "
              f"{_f(v['thesis_cost'], '8.3f')} {v['optimised_not_dearer']:14d}")


def _load() -> list[float] | None:
    """The machine's 1, 5 and 15 minute load averages (None where the OS has none)."""
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except (AttributeError, OSError):
        return None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short run (10 scenes per object)")
    ap.add_argument("--per-object", type=int, default=100)
    ap.add_argument("--truth", action="store_true", help="plan on ground-truth boxes")
    ap.add_argument("--no-oracle", action="store_true",
                    help="skip the planner-space search (the independent oracle always runs)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--verbose", action="store_true")
    ap.add_argument("--only", help="comma-separated object names to run")
    ap.add_argument("--object-margin", type=float, help="planner's object margin (m)")
    ap.add_argument("--workers", type=int, default=None,
                    help="local worker processes (planning times are measured in each)")
    ap.add_argument("--ray", metavar="ADDRESS", default=None,
                    help='run on a Ray cluster ("local" starts one on this machine)')
    ap.add_argument("--order", choices=("rotate", "fixed"), default="rotate",
                    help="order of the strategies in a scene: rotated from scene to scene "
                         "(default) or always optimised, thesis, position_only")
    ap.add_argument("--out", default="benchmarks/results/grasp.json")
    ap.add_argument("--report", metavar="JSON", help="print the tables of an earlier run")
    args = ap.parse_args()
    if args.report:
        data = json.loads(Path(args.report).read_text())
        print_table(summarise(data["rows"]), data["mode"])
        return
    if args.quick:
        args.per_object = min(args.per_object, 10)
    load_start = _load()
    result = run(args)
    load_end = _load()
    mode = "ground-truth boxes" if args.truth else "perceived boxes (rendered Kinect cloud)"
    summary = summarise(result["rows"])
    print_table(summary, mode)
    print(f"\nload average (1, 5, 15 min) at the start {load_start}, at the end {load_end}; "
          f"strategy order: {args.order}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({
        "benchmark": "grasp", "mode": mode, "per_object": args.per_object, "seed": args.seed,
        "machine": {"python": platform.python_version(), "processor": platform.processor(),
                    "node_cores": os.cpu_count()},
        "wall_s": result["wall_s"], "workers": args.workers, "ray": args.ray,
        "order": args.order, "load_average": {"start": load_start, "end": load_end},
        "summary": summary, "rows": result["rows"],
    }, indent=1, default=lambda v: v.tolist() if hasattr(v, "tolist") else str(v)))
    print(f"\nwrote {out}")


if __name__ == "__main__":
    main()
