"""IK benchmark: the thesis' 150-target experiment and TRAC-IK's random-configuration protocol.

    PYTHONPATH=src python benchmarks/ik.py [--quick] [--out PATH]

Part 1 (thesis, Figures 6.18-6.22 / Table 6.3): 150 Cartesian targets spread
over the sampled workspace with grasp-like orientations (top-down with any yaw
from the top-down grasp map, side approaches from the side map), solved by the
geometric, NLP and QP
solvers on Justina's right arm: targets solved, time when solved and when not,
cost, how often each has the lower cost, paired t-test on the cost.

Part 2 (TRAC-IK's protocol): random in-limit configurations turned into
targets by FK, seeds at mid-limits and random, on Justina's arm and the
Franka Panda (fingers locked): success, median / mean / p95 time and the
thesis cost against TRAC-IK (pytracik, Speed 5 ms and Distance 5 ms; skipped
when pytracik is missing). Part 3: targets out of reach, time to reject.
Part 4: the NLP's default iteration alone and polished by sqpmethod / ipopt.
Part 5 (speed, the table of issue 15): on both arms, the same random in-limit
targets with mid-limit seeds solved by each solver in turn, target after target, in a
random order per target (so a change of the machine's load hits every solver alike): single solves
through ``solve_ik`` and through the solvers' checked-input path
(``validate=False``), the grid search the geometric solver used before, TRAC-IK
Speed 5 ms; ``solve_ik_batch`` on batches of 1000 (time per target); targets
out of reach. Ratios are to TRAC-IK's median in the same run; the load average
is recorded before and after.
Every solution is checked by pinocchio FK (1e-4 m, 1e-3 rad) and the limits,
with this script's own rotation-angle formula.
"""

from __future__ import annotations

import argparse
import glob
import json
import math
import os
import platform
import site
import time
from pathlib import Path

import numpy as np
from scipy import stats
from scipy.spatial.transform import Rotation

from optgrasp.ik import get_solver, solve_ik, solve_ik_batch
from optgrasp.ik.geometric import GeometricIK
from optgrasp.robot import justina_urdf, load_robot
from optgrasp.workspace import build_workspace

try:
    import pytracik
except ImportError:  # pragma: no cover - optional
    pytracik = None

POS_TOL, ORI_TOL = 1e-4, 1e-3


def panda_robot():
    for root in site.getsitepackages():
        hits = glob.glob(f"{root}/cmeel.prefix/share/example-robot-data/robots/"
                         "panda_description/urdf/panda.urdf")
        if hits:
            robot = load_robot(urdf=hits[0], tip="panda_hand_tcp",
                               locked={"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0})
            return robot, Path(hits[0])
    return None, None


def check(robot, q, T) -> bool:
    """Independent success test: in limits, pinocchio FK within 0.1 mm and 1 mrad."""
    if q is None or np.any(~np.isfinite(q)) or np.any(q < robot.lower - 1e-12) \
            or np.any(q > robot.upper + 1e-12):
        return False
    F = robot.fk(q)
    angle = Rotation.from_matrix(F[:3, :3].T @ T[:3, :3]).magnitude()
    return float(np.linalg.norm(F[:3, 3] - T[:3, 3])) <= POS_TOL and angle <= ORI_TOL


def cost(q) -> float:
    return 0.5 * float(np.abs(q).sum())


def summary(times) -> dict:
    t = np.asarray(times) * 1e3
    if t.size == 0:
        return {"n": 0, "median_ms": None, "mean_ms": None, "p95_ms": None}
    return {"n": int(t.size), "median_ms": float(np.median(t)), "mean_ms": float(t.mean()),
            "p95_ms": float(np.percentile(t, 95))}


def fmt(x, digits=3) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


# -- solvers under test -------------------------------------------------------------------
def ours(robot, method, seed_mode):
    def run(T, seed):
        t0 = time.perf_counter()
        res = solve_ik(robot, T, method=method, seed=seed if seed_mode else None)
        dt = time.perf_counter() - t0
        return (res.q if res.success else None), dt
    return run


class TracIK:
    def __init__(self, robot, urdf: Path, base: str, tip: str, mode: str, timeout=0.005):
        kind = getattr(pytracik.SolveType, mode)
        self.solver = pytracik.TRAC_IK(base, tip, urdf.read_text(), timeout, 1e-5, kind)
        # its URDF parser reads <safety_controller> limits as zero: set them explicitly
        pytracik.set_joint_limits(self.solver, list(robot.lower), list(robot.upper))

    def __call__(self, T, seed, quat):
        t0 = time.perf_counter()
        out = pytracik.ik(self.solver, seed, T[0, 3], T[1, 3], T[2, 3], *quat)
        dt = time.perf_counter() - t0
        return (np.asarray(out[1:]) if out[0] >= 0 else None), dt


# -- part 1: the thesis' experiment ---------------------------------------------------------
def grasp_targets(robot, n, rng):
    """Half top-down, half side grasps at positions drawn from the workspace's grasp maps.

    Top-down: tool z straight down, any yaw. Side: approach horizontal pointing
    away from the shoulder (+-45 deg), tilted down by up to 30 deg, any roll
    in +-90 deg. Positions: a random voxel of the matching map, jittered inside it.
    """
    ws = build_workspace(robot, n_samples=200_000, voxel=0.03, seed=0)
    shoulder = robot.dh_base_pose[:3, 3]
    down = np.array([[1, 0, 0], [0, -1, 0], [0, 0, -1.0]])
    out = []
    for i in range(n):
        kind = "top_down" if i % 2 == 0 else "side"
        centres = ws.centers(kind)
        p = centres[rng.integers(len(centres))] + rng.uniform(-0.5, 0.5, 3) * ws.voxel
        if kind == "top_down":
            R = Rotation.from_euler("z", rng.uniform(-np.pi, np.pi)).as_matrix() @ down
        else:
            azimuth = math.atan2(p[1] - shoulder[1], p[0] - shoulder[0]) + \
                rng.uniform(-np.pi / 4, np.pi / 4)
            tilt, roll = rng.uniform(0.0, np.pi / 6), rng.uniform(-np.pi / 2, np.pi / 2)
            z = np.array([math.cos(tilt) * math.cos(azimuth), math.cos(tilt) * math.sin(azimuth),
                          -math.sin(tilt)])
            x0 = np.cross(z, [0.0, 0.0, 1.0])
            x0 /= np.linalg.norm(x0)
            y0 = np.cross(z, x0)
            R = np.column_stack([x0, y0, z]) @ Rotation.from_euler("z", roll).as_matrix()
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, p
        out.append(T)
    return out


def thesis_experiment(robot, n, rng) -> dict:
    targets = grasp_targets(robot, n, rng)
    methods = {"geometric": ours(robot, "geometric", False), "nlp": ours(robot, "nlp", False),
               "qp": ours(robot, "qp", False)}
    rows = {}
    for name, run in methods.items():
        run(targets[0], None)
        qs, times = [], []
        for T in targets:
            q, dt = run(T, None)
            qs.append(q if check(robot, q, T) else None)
            times.append(dt)
        rows[name] = (qs, np.array(times))
    table = {}
    for name, (qs, times) in rows.items():
        ok = np.array([q is not None for q in qs])
        costs = [cost(q) for q in qs if q is not None]
        table[name] = {"solved": int(ok.sum()), "of": n, "time_solved": summary(times[ok]),
                       "time_unsolved": summary(times[~ok]),
                       "mean_cost": float(np.mean(costs)) if costs else None}
    pairs = {}
    names = list(rows)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            both = [(cost(qa), cost(qb)) for qa, qb in zip(rows[a][0], rows[b][0], strict=True)
                    if qa is not None and qb is not None]
            if len(both) < 2:
                continue
            ca, cb = np.array(both).T
            t, p = stats.ttest_rel(ca, cb) if np.any(np.abs(ca - cb) > 1e-12) else (None, None)
            pairs[f"{a} vs {b}"] = {
                "both_solved": len(both), f"{a}_lower": int(np.sum(ca < cb - 1e-9)),
                f"{b}_lower": int(np.sum(cb < ca - 1e-9)),
                "ties": int(np.sum(np.abs(ca - cb) <= 1e-9)),
                "t": None if t is None else float(t), "p": None if p is None else float(p)}
    return {"per_method": table, "pairs": pairs}


# -- part 2: TRAC-IK's protocol -------------------------------------------------------------
def tracik_protocol(robot, urdf, base, tip, n, rng, qp_max, label) -> dict:
    Q = robot.random_q(n, rng)
    targets = [robot.fk(q) for q in Q]
    quats = [Rotation.from_matrix(T[:3, :3]).as_quat() for T in targets]
    seeds = {"mid": [robot.mid] * n, "random": list(robot.random_q(n, rng))}
    solvers = {"ours auto": (ours(robot, "auto", True), n)}
    if robot.arm is not None:
        solvers["ours nlp"] = (ours(robot, "nlp", True), n)
    solvers["ours qp"] = (ours(robot, "qp", True), min(n, qp_max))
    if pytracik is not None:
        for mode in ("Speed", "Distance"):
            solvers[f"TRAC-IK {mode} 5ms"] = (TracIK(robot, urdf, base, tip, mode), n)
    out = {}
    for seed_name, seed_list in seeds.items():
        for name, (run, count) in solvers.items():
            is_trac = name.startswith("TRAC")
            def call(i, run=run, seed_list=seed_list, is_trac=is_trac):
                if is_trac:
                    return run(targets[i], seed_list[i], quats[i])
                return run(targets[i], seed_list[i])
            for i in range(min(20, count)):       # warm process
                call(i)
            times, qs = np.empty(count), []
            for i in range(count):
                q, times[i] = call(i)
                qs.append(q if check(robot, q, targets[i]) else None)
            ok = np.array([q is not None for q in qs])
            out[f"{seed_name} | {name}"] = {
                "robot": label, "seed": seed_name, "solver": name, "targets": count,
                "success": float(ok.mean()), "time_all": summary(times),
                "time_solved": summary(times[ok]), "time_unsolved": summary(times[~ok]),
                "costs": [cost(q) if q is not None else None for q in qs]}
    # cost against TRAC-IK Speed, same targets and seeds
    for row in out.values():
        ref = out.get(f"{row['seed']} | TRAC-IK Speed 5ms")
        if ref is None or row["solver"].startswith("TRAC"):
            continue
        # "ours qp" runs on the first min(n, qp_max) targets only
        pairs = [(a, b) for a, b in zip(row["costs"], ref["costs"], strict=False)
                 if a is not None and b is not None]
        if pairs:
            a, b = np.array(pairs).T
            row["lower_cost_than_tracik_speed"] = float(np.mean(a < b - 1e-9))
    for row in out.values():
        c = [x for x in row.pop("costs") if x is not None]
        row["mean_cost"] = float(np.mean(c)) if c else None
    return out


# -- part 3: unreachable targets -----------------------------------------------------------
def far_targets(robot, n, rng) -> list:
    """``n`` tool poses (base frame) 1.5-3 m beyond the mid-limit pose, in random directions:
    out of reach of any arm here."""
    T0 = robot.fk(robot.mid)
    targets = []
    for _ in range(n):
        d = rng.normal(size=3)
        T = T0.copy()
        T[:3, 3] = T0[:3, 3] + d / np.linalg.norm(d) * rng.uniform(1.5, 3.0)
        targets.append(T)
    return targets


def unreachable(robot, urdf, base, tip, n, rng, label) -> dict:
    targets = far_targets(robot, n, rng)
    quats = [Rotation.from_matrix(T[:3, :3]).as_quat() for T in targets]
    out = {}
    for method in ("auto", "nlp", "qp"):
        times = []
        for T in targets:
            t0 = time.perf_counter()
            res = solve_ik(robot, T, method=method)
            times.append(time.perf_counter() - t0)
            assert not res.success
        out[f"ours {method}"] = {"robot": label, **summary(times)}
    if pytracik is not None:
        run = TracIK(robot, urdf, base, tip, "Speed")
        # TRAC-IK runs on the first tenth of the targets (at least 5) only
        times = [run(T, robot.mid, q)[1]
                 for T, q in zip(targets[: max(5, n // 10)], quats, strict=False)]
        out["TRAC-IK Speed 5ms"] = {"robot": label, **summary(times)}
    return out


# -- part 4: NLP backends ------------------------------------------------------------------
def nlp_backends(robot, n, rng, label) -> dict:
    """The default compiled Levenberg-Marquardt iteration alone and followed by CasADi's
    sqpmethod (qrqp) or ipopt on the constrained problem, same targets, mid-limit seeds."""
    from optgrasp.ik.nlp import NlpIK
    targets = [robot.fk(q) for q in robot.random_q(n, rng)]
    out = {}
    for backend in ("dls", "sqpmethod", "ipopt"):
        solver = NlpIK(robot, backend=backend)
        solver.solve(targets[0], seed=robot.mid)
        times, costs, ok = [], [], 0
        for T in targets:
            t0 = time.perf_counter()
            res = solver.solve(T, seed=robot.mid, validate=False)
            times.append(time.perf_counter() - t0)
            if check(robot, res.q, T) and res.success:
                ok += 1
                costs.append(cost(res.q))
        out[backend] = {"robot": label, "success": ok / n, **summary(times),
                        "mean_cost": float(np.mean(costs)) if costs else None}
    return out


# -- part 5: speed, single and batch, one interleaved run ------------------------------------
def load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def single_solvers(robot, urdf, base, tip, label):
    """name -> call(T, seed, quat) -> (q or None, seconds)."""
    def timed(f):
        def run(T, seed, quat):
            t0 = time.perf_counter()
            res = f(T, seed)
            dt = time.perf_counter() - t0
            return (res.q if res.success else None), dt
        return run

    out = {}
    if label == "Justina":
        geo = get_solver(robot, "geometric", search="golden")     # what solve_ik runs
        grid = GeometricIK(robot, search="grid")
        out["ours auto (solve_ik)"] = timed(lambda T, s: solve_ik(robot, T, seed=s))
        out["ours geometric (solve_ik)"] = timed(
            lambda T, s: solve_ik(robot, T, "geometric", seed=s))
        out["ours geometric, checked-input path"] = timed(
            lambda T, s: geo.solve(T, s, None, validate=False))
        out["ours geometric, grid search (before)"] = timed(
            lambda T, s: grid.solve(T, s, None, validate=False))
    nlp = get_solver(robot, "nlp")
    out["ours nlp (solve_ik)"] = timed(lambda T, s: solve_ik(robot, T, "nlp", seed=s))
    out["ours nlp, checked-input path"] = timed(lambda T, s: nlp.solve(T, s, None,
                                                                       validate=False))
    if pytracik is not None:
        trac = TracIK(robot, urdf, base, tip, "Speed")
        out["TRAC-IK Speed 5ms"] = lambda T, seed, quat: trac(T, seed, quat)
    return out


def speed_rows(robot, urdf, base, tip, n, n_batch, reps, rng, label) -> dict:
    Q = robot.random_q(n, rng)
    targets = [robot.fk(q) for q in Q]
    quats = [Rotation.from_matrix(T[:3, :3]).as_quat() for T in targets]
    seed = robot.mid
    solvers = single_solvers(robot, urdf, base, tip, label)
    for run in solvers.values():                    # warm process, compiled code loaded
        for i in range(20):
            run(targets[i], seed, quats[i])
    times = {k: np.empty(n) for k in solvers}
    qs = {k: [None] * n for k in solvers}
    names = list(solvers)
    order = np.random.default_rng(7)
    # interleaved, in a fresh random order per target: the same load and caches for everyone,
    # and no solver always runs right after TRAC-IK (whose second thread may still be stopping)
    for i in range(n):
        for name in order.permutation(names):
            q, times[name][i] = solvers[name](targets[i], seed, quats[i])
            qs[name][i] = q if check(robot, q, targets[i]) else None
    rows = {name: _row(label, "single", name, qs[name], times[name]) for name in solvers}
    batch_targets = np.array([robot.fk(q) for q in robot.random_q(n_batch, rng)])
    methods = ["auto", "nlp"] if label == "Justina" else ["nlp"]
    for method, threads in [(m, t) for m in methods for t in (None, 1)]:
        solve_ik_batch(robot, batch_targets[:20], method, seeds=seed, threads=threads)
        per = []
        for _ in range(reps):
            t0 = time.perf_counter()
            res = solve_ik_batch(robot, batch_targets, method, seeds=seed, threads=threads)
            per.append((time.perf_counter() - t0) / n_batch)
        bq = [q if check(robot, q, T) else None for q, T in zip(res.q, batch_targets, strict=True)]
        name = f"{method}, {os.cpu_count() if threads is None else threads} thread(s)"
        rows[f"ours {name} (solve_ik_batch)"] = _row(label, "batch", name, bq, np.array(per))
    ref = rows.get("TRAC-IK Speed 5ms")
    for row in rows.values():
        if ref is not None:
            row["ratio_to_tracik_median"] = row["median_ms"] / ref["median_ms"]
    return rows


def _row(label, kind, name, qs, times) -> dict:
    ok = [q for q in qs if q is not None]
    t = summary(times)
    return {"robot": label, "kind": kind, "solver": name, "n": len(qs),
            "success": len(ok) / len(qs), "median_ms": t["median_ms"], "p95_ms": t["p95_ms"],
            "mean_cost": float(np.mean([cost(q) for q in ok])) if ok else None}


def speed_unreachable(robot, urdf, base, tip, n, rng, label) -> dict:
    targets = far_targets(robot, n, rng)
    rows = {}
    for method in (["auto", "nlp"] if label == "Justina" else ["nlp"]):
        solve_ik(robot, targets[0], method)
        times = []
        for T in targets:
            t0 = time.perf_counter()
            res = solve_ik(robot, T, method)
            times.append(time.perf_counter() - t0)
            assert not res.success
        rows[f"ours {method} (solve_ik)"] = {"robot": label, "kind": "unreachable",
                                              "solver": method, **summary(times)}
    if pytracik is not None:
        run = TracIK(robot, urdf, base, tip, "Speed")
        quats = [Rotation.from_matrix(T[:3, :3]).as_quat() for T in targets]
        # TRAC-IK runs on the first tenth of the targets (at least 5) only
        times = [run(T, robot.mid, q)[1]
                 for T, q in zip(targets[: max(5, n // 10)], quats, strict=False)]
        rows["TRAC-IK Speed 5ms"] = {"robot": label, "kind": "unreachable", "solver": "TRAC-IK",
                                     **summary(times)}
    for row in rows.values():
        row["share_of_tracik_timeout"] = row["median_ms"] / 5.0
    return rows


def speed_hard(robot, urdf, base, tip, n, rng, label) -> dict:
    """Reachable positions with uniformly random orientations: mostly without an in-limit
    solution; the time spent on the targets each solver does not solve."""
    targets = []
    for q in robot.random_q(n, rng):
        T = robot.fk(q)
        T[:3, :3] = Rotation.random(random_state=int(rng.integers(2**31))).as_matrix()
        targets.append(T)
    quats = [Rotation.from_matrix(T[:3, :3]).as_quat() for T in targets]
    runs = {f"ours {m} (solve_ik)": (lambda T, s, qt, m=m: _timed_solve(robot, T, m))
            for m in (["geometric", "auto"] if label == "Justina" else ["nlp"])}
    if pytracik is not None:
        runs["TRAC-IK Speed 5ms"] = TracIK(robot, urdf, base, tip, "Speed")
    rows = {}
    for name, run in runs.items():
        run(targets[0], robot.mid, quats[0])
        out = [run(T, robot.mid, qt) for T, qt in zip(targets, quats, strict=True)]
        ok = np.array([check(robot, q, T) for (q, _), T in zip(out, targets, strict=True)])
        t = np.array([dt for _, dt in out])
        fail = summary(t[~ok])
        rows[name] = {"robot": label, "kind": "random orientation", "solver": name, "n": n,
                      "success": float(ok.mean()), "unsolved_median_ms": fail["median_ms"],
                      "unsolved_p95_ms": fail["p95_ms"]}
    return rows


def _timed_solve(robot, T, method):
    t0 = time.perf_counter()
    res = solve_ik(robot, T, method, seed=robot.mid)
    return (res.q if res.success else None), time.perf_counter() - t0


def print_speed(rows: dict) -> None:
    print(f"{'arm':<8} {'kind':<6} {'solver':<38} {'n':>5} {'success':>8} {'median ms':>10} "
          f"{'p95 ms':>8} {'mean cost':>10} {'/ TRAC-IK':>10}")
    for r in rows.values():
        ratio = r.get("ratio_to_tracik_median")
        print(f"{r['robot']:<8} {r['kind']:<6} {r['solver']:<38} {r['n']:>5} "
              f"{100 * r['success']:>7.2f}% {fmt(r['median_ms'], 4):>10} "
              f"{fmt(r['p95_ms'], 4):>8} {fmt(r['mean_cost']):>10} "
              f"{'-' if ratio is None else f'{ratio:.3f}':>10}")


def speed(arms, n, n_batch, reps, n_unreach, rng) -> dict:
    report = {"load_before": load(), "targets": n, "batch": n_batch, "batch_repeats": reps}
    report["rows"], report["unreachable"], report["random_orientation"] = {}, {}, {}
    for robot, urdf, base, tip, label in arms:
        rows = speed_rows(robot, urdf, base, tip, n, n_batch, reps, rng, label)
        report["rows"].update({f"{label} | {k}": v for k, v in rows.items()})
        ur = speed_unreachable(robot, urdf, base, tip, n_unreach, rng, label)
        report["unreachable"].update({f"{label} | {k}": v for k, v in ur.items()})
        hard = speed_hard(robot, urdf, base, tip, n_unreach // 2, rng, label)
        report["random_orientation"].update({f"{label} | {k}": v for k, v in hard.items()})
    report["load_after"] = load()
    print(f"\n== Speed (issue 15): {n} random in-limit targets, mid-limit seed, interleaved; "
          f"batches of {n_batch} x {reps}; load average before {report['load_before']} ==")
    print_speed(report["rows"])
    print(f"-- targets 1.5-3 m beyond the mid-limit pose ({n_unreach}): time to reject")
    for r in report["unreachable"].values():
        print(f"   {r['robot']:<8} {r['solver']:<10} n={r['n']:<5} median "
              f"{fmt(r['median_ms'], 4)} ms, p95 {fmt(r['p95_ms'], 4)} ms, "
              f"{100 * r['share_of_tracik_timeout']:.2f} % of TRAC-IK's 5 ms timeout")
    print("-- reachable positions, random orientations: time spent on the unsolved ones")
    for r in report["random_orientation"].values():
        print(f"   {r['robot']:<8} {r['solver']:<28} n={r['n']:<4} solved "
              f"{100 * r['success']:.1f} %, unsolved median {fmt(r['unsolved_median_ms'], 4)} "
              f"ms, p95 {fmt(r['unsolved_p95_ms'], 4)} ms")
    print(f"load average after {report['load_after']}")
    return report


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short run (well under a minute)")
    ap.add_argument("--out", default="benchmarks/results/ik.json")
    ap.add_argument("--n", type=int, default=None, help="targets of the TRAC-IK protocol")
    ap.add_argument("--speed-only", action="store_true",
                    help="only part 5 (speed: single, batch, unreachable)")
    ap.add_argument("--speed-n", type=int, default=None, help="targets of part 5")
    args = ap.parse_args()
    n_trac = args.n or (300 if args.quick else 10_000)
    qp_max = 100 if args.quick else 2000
    rng = np.random.default_rng(2018)
    justina = load_robot()
    panda, panda_urdf = panda_robot()
    report = {"settings": {"quick": args.quick, "tracik_targets": n_trac, "qp_targets": qp_max,
                           "thesis_targets": 150, "pytracik": pytracik is not None,
                           "python": platform.python_version(), "machine": platform.machine(),
                           "cpus": os.cpu_count()}}
    arms = [(justina, justina_urdf(), "base_link", "right_tool", "Justina")]
    if panda is not None:
        arms.append((panda, panda_urdf, "panda_link0", "panda_hand_tcp", "Panda"))
    n_speed = args.speed_n or (300 if args.quick else 2000)
    if args.speed_only:
        report["speed"] = speed(arms, n_speed, 100 if args.quick else 1000,
                                3 if args.quick else 5, 50 if args.quick else 500,
                                np.random.default_rng(15))
        write(report, args.out)
        return

    print("== Thesis experiment: 150 grasp-like targets over the workspace (Justina) ==")
    th = thesis_experiment(justina, 150, rng)
    report["thesis"] = th
    print(f"{'method':<10} {'solved':>7} {'t solved med/p95 ms':>22} {'t unsolved med/p95 ms':>24}"
          f" {'mean cost':>10}")
    for name, r in th["per_method"].items():
        s, u = r["time_solved"], r["time_unsolved"]
        print(f"{name:<10} {r['solved']:>3}/{r['of']:<3} {fmt(s['median_ms']):>10} / "
              f"{fmt(s['p95_ms']):<9} {fmt(u['median_ms']):>11} / {fmt(u['p95_ms']):<10} "
              f"{fmt(r['mean_cost']):>10}")
    for pair, r in th["pairs"].items():
        a, b = pair.split(" vs ")
        print(f"  {pair}: both solved {r['both_solved']}, {a} lower {r[f'{a}_lower']}, "
              f"{b} lower {r[f'{b}_lower']}, ties {r['ties']}, " +
              ("identical costs" if r["t"] is None else
               f"paired t = {r['t']:.3f}, p = {r['p']:.3g}"))

    report["tracik_protocol"] = {}
    report["unreachable"] = {}
    for robot, urdf, base, tip, label in arms:
        print(f"\n== TRAC-IK protocol on {label}: {n_trac} random in-limit targets ==")
        rows = tracik_protocol(robot, urdf, base, tip, n_trac, rng, qp_max, label)
        report["tracik_protocol"][label] = rows
        print(f"{'seed':<7} {'solver':<22} {'n':>6} {'success':>8} {'median':>8} {'mean':>8} "
              f"{'p95 ms':>8} {'mean cost':>10} {'cost < TRAC-IK':>15}")
        for r in rows.values():
            t = r["time_all"]
            lower = r.get("lower_cost_than_tracik_speed")
            print(f"{r['seed']:<7} {r['solver']:<22} {r['targets']:>6} {100 * r['success']:>7.2f}% "
                  f"{fmt(t['median_ms']):>8} {fmt(t['mean_ms']):>8} {fmt(t['p95_ms']):>8} "
                  f"{fmt(r['mean_cost']):>10} "
                  f"{'-' if lower is None else f'{100 * lower:.1f}%':>15}")
        ur = unreachable(robot, urdf, base, tip, 50 if args.quick else 1000, rng, label)
        report["unreachable"][label] = ur
        print(f"-- {label}, targets 1.5-3 m beyond the mid-limit pose: time to reject (ms)")
        for name, r in ur.items():
            print(f"   {name:<20} n={r['n']:<5} median {fmt(r['median_ms'], 4)}  "
                  f"p95 {fmt(r['p95_ms'], 4)}")

    report["nlp_backends"] = {}
    for robot, label in [(a[0], a[4]) for a in arms]:
        rows = nlp_backends(robot, 30 if args.quick else 300, rng, label)
        report["nlp_backends"][label] = rows
        print(f"\n== NLP backends on {label} ({rows['dls']['n']} targets, mid-limit seed) ==")
        print(f"{'backend':<10} {'success':>8} {'median':>8} {'p95 ms':>8} {'mean cost':>10}")
        for name, r in rows.items():
            print(f"{name:<10} {100 * r['success']:>7.2f}% {fmt(r['median_ms']):>8} "
                  f"{fmt(r['p95_ms']):>8} {fmt(r['mean_cost']):>10}")

    # its own generator: parts 1-4 see the targets they always saw
    report["speed"] = speed(arms, n_speed, 100 if args.quick else 1000, 3 if args.quick else 5,
                            50 if args.quick else 500, np.random.default_rng(15))
    write(report, args.out)


def write(report: dict, path: str) -> None:
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=1))
    print(f"\nwrote {out}")


if __name__ == "__main__":
    main()
