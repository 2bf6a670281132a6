"""Table plane and objects: the thesis' Algorithm 1/2 against the table-prior pipeline, side by side.

Reproduces the thesis' Table 6.1 (RANSAC, t = 0.02 m, 1000 iterations: time and
relative error of the inlier count against a known table plane) and its
iteration sweep, on the mOSD learn scenes (real Kinect clouds with labels) and
on synthetic scenes (plus "wall" scenes where a wall and the floor fill
most of the view, the case the table prior is for). For every setting and both methods: median and p95 time
of the plane search and of the whole perception step (plane + objects +
features), table IoU against the labels, normal-angle error, inlier-count
relative error, and ground-truth objects matched by a detection (IoU >= 0.5).

    PYTHONPATH=src python benchmarks/perception.py [--quick] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

from optgrasp.errors import NoTableFound
from optgrasp.perception import load_cloud, perceive
from optgrasp.perception.orientation import thesis_axis_angle
from optgrasp.perception.synthetic import CATALOGUE, make_scene, place

ROOT = Path(__file__).resolve().parents[1]
MOSD = ROOT.parent / "shared" / "data" / "mosd" / "learn"
SWEEP = (1000, 600, 200, 100, 50, 30, 24, 20)
THESIS = {"time_ms": 701.5, "inlier_rel_error_pct": 8.78, "previous_time_ms": 96.24,
          "previous_inlier_rel_error_pct": 39.95}


def reference_plane(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares plane through the ground-truth table points, normal toward the camera side."""
    p = points.astype(np.float64)
    c = p.mean(axis=0)
    _, vecs = np.linalg.eigh((p - c).T @ (p - c))
    n = vecs[:, 0]
    return n, float(-n @ c)


def random_layout(rng: np.random.Generator, count: int, x_range: tuple[float, float] = (0.45, 0.95)) -> list:
    """``count`` catalogue objects at random non-overlapping places and yaws on the table."""
    names = list(CATALOGUE)
    placed: list = []
    while len(placed) < count:
        name = names[int(rng.integers(len(names)))]
        x, y = rng.uniform(*x_range), rng.uniform(-0.4, 0.4)
        r = 0.5 * np.hypot(*CATALOGUE[name].size[:2])
        if all(np.hypot(x - o.x, y - o.y) > r + 0.5 * np.hypot(*o.size[:2]) + 0.02 for o in placed):
            placed.append(place(name, x, y, rng.uniform(0, np.pi)))
    return placed


class Case:
    """A cloud with its ground truth: table mask, object masks, reference plane."""

    def __init__(self, name: str, cloud, table: np.ndarray, objects: list[np.ndarray]):
        self.name, self.cloud, self.table, self.objects = name, cloud, table, objects
        self.normal, self.offset = reference_plane(cloud.points[table])
        dist = np.abs(cloud.flat @ self.normal.astype(np.float32) + np.float32(self.offset))
        self.ref_count = {t: int(np.count_nonzero(dist < t)) for t in (0.01, 0.02)}


def mosd_cases(limit: int | None) -> list[Case]:
    files = sorted(MOSD.glob("learn*.pcd"), key=lambda p: int(p.stem[5:]))[:limit]
    cases = []
    for path in files:
        cloud = load_cloud(path)
        lab = cloud.labels
        ids = np.unique(lab[lab >= 20] // 10)
        cases.append(Case(path.stem, cloud, (lab >= 1) & (lab <= 9), [lab // 10 == k for k in ids]))
    return cases


def synthetic_cases(count: int) -> list[Case]:
    cases = []
    for i in range(count):
        rng = np.random.default_rng(100 + i)
        scene = make_scene(random_layout(rng, int(rng.integers(2, 6))), rng=rng)
        lab = scene.labels
        objs = [lab == 20 + 10 * k for k in range(len(scene.objects))]
        cases.append(Case(f"synthetic{i}", scene.cloud, lab == 1, objs))
    return cases


def hard_cases(count: int) -> list[Case]:
    """The head tilted up (0.45 rad): a wall at x = 1.25 m and the floor fill three quarters of the view."""
    from optgrasp.perception.synthetic import Table, head_camera_pose

    cases = []
    for i in range(count):
        rng = np.random.default_rng(200 + i)
        # the head looks far: the table is in view from x = 0.68 m on
        scene = make_scene(random_layout(rng, 3, (0.78, 0.92)), Table(x_range=(0.3, 1.0)),
                           camera_pose=head_camera_pose(0.0, 0.45), wall_x=1.25, rng=rng)
        lab = scene.labels
        cases.append(Case(f"wall{i}", scene.cloud, lab == 1, [lab == 20 + 10 * k for k in range(len(scene.objects))]))
    return cases


def evaluate(case: Case, method: str, iterations: int, seed: int) -> dict:
    if method == "thesis":
        kw = dict(plane_method="thesis", object_method="thesis",
                  plane_options={"iterations": iterations, "rng": seed})
    else:
        kw = dict(plane_options={"max_iterations": iterations, "rng": seed})
    t0 = time.perf_counter()
    try:
        scene = perceive(case.cloud, **kw)
    except NoTableFound:
        return {"found": False, "time_total": time.perf_counter() - t0}
    plane = scene.plane
    inl = plane.inliers
    masks = [o.mask(case.cloud.shape) for o in scene.objects]
    matched = sum(
        max(((g & m).sum() / (g | m).sum() for m in masks), default=0.0) >= 0.5 for g in case.objects
    )
    ref = case.ref_count[0.02 if plane.threshold >= 0.015 else 0.01]
    return {
        "found": True,
        "time_plane": plane.time_s,
        "time_total": scene.time_total,
        "iterations_used": plane.iterations,
        "iou": float((inl & case.table).sum() / (inl | case.table).sum()),
        "angle_deg": float(np.degrees(np.arccos(min(1.0, abs(plane.normal @ case.normal))))),
        "inlier_rel_err": abs(plane.inlier_count - ref) / ref,
        "objects_found": len(scene.objects),
        "objects_matched": int(matched),
        "objects_total": len(case.objects),
    }


def summarise(rows: list[dict]) -> dict:
    ok = [r for r in rows if r["found"]]
    def stat(key: str, fn) -> float:
        return float(fn([r[key] for r in ok])) if ok else float("nan")
    tp = [r["time_plane"] for r in ok] or [np.nan]
    tt = [r["time_total"] for r in rows]
    return {
        "runs": len(rows), "found": len(ok),
        "plane_ms_median": 1e3 * float(np.median(tp)), "plane_ms_p95": 1e3 * float(np.percentile(tp, 95)),
        "total_ms_median": 1e3 * float(np.median(tt)), "total_ms_p95": 1e3 * float(np.percentile(tt, 95)),
        "iterations_median": stat("iterations_used", np.median),
        # a scene with no plane counts as IoU 0
        "iou_mean": float(np.mean([r["iou"] if r["found"] else 0.0 for r in rows])),
        "iou_min": float(min(r["iou"] if r["found"] else 0.0 for r in rows)),
        "angle_deg_median": stat("angle_deg", np.median),
        "angle_deg_max": stat("angle_deg", np.max),
        "inlier_rel_err_pct_mean": 100 * stat("inlier_rel_err", np.mean),
        "objects_matched": int(sum(r.get("objects_matched", 0) for r in rows)),
        "objects_total": int(sum(r.get("objects_total", 0) for r in rows)) if ok else 0,
        "objects_found": int(sum(r.get("objects_found", 0) for r in rows)),
    }


HEADER = (f"{'data':<10} {'method':<7} {'k':>5} {'found':>6} {'iters':>6} {'plane ms':>15} "
          f"{'total ms':>15} {'IoU mean/min':>13} {'angle med/max':>14} {'inl.err%':>8} {'objects':>12}")


def fmt(data: str, method: str, k: int, s: dict, n_obj_total: int) -> str:
    return (f"{data:<10} {method:<7} {k:>5} {s['found']:>3}/{s['runs']:<2} {s['iterations_median']:>6.0f} "
            f"{s['plane_ms_median']:>7.1f}/{s['plane_ms_p95']:<7.1f} {s['total_ms_median']:>7.1f}/{s['total_ms_p95']:<7.1f} "
            f"{s['iou_mean']:>6.3f}/{s['iou_min']:<6.3f} {s['angle_deg_median']:>6.2f}/{s['angle_deg_max']:<7.2f} "
            f"{s['inlier_rel_err_pct_mean']:>8.2f} {s['objects_matched']:>4}/{n_obj_total:<3}({s['objects_found']})")


def orientation_study(captures: int) -> list[dict]:
    """Boxes at 0, 45 and 90 deg: yaw and height error of ours (minimum-area rectangle, mean-shift top)
    against the thesis (PCA major axis folded as in its measurement; height = highest point)."""
    out = []
    for name, model in CATALOGUE.items():
        if model.shape != "box":
            continue
        for deg in (0, 45, 90):
            yaw = np.radians(deg)
            ours_yaw, thesis_yaw, ours_h, thesis_h = [], [], [], []
            for c in range(captures):
                scene = make_scene([place(name, 0.6, -0.05, yaw)], rng=1000 * deg + c)
                res = perceive(scene.cloud)
                if not res.objects:
                    continue
                obj = res.objects[0]
                ours_yaw.append(_fold_error(obj.yaw, yaw))
                # the thesis measures the major axis against the robot's y axis
                thesis_yaw.append(_fold_error(thesis_axis_angle(obj.axes), yaw - np.pi / 2))
                h = res.plane.signed_distance(obj.points)
                ours_h.append(obj.height - model.size[2])
                thesis_h.append(float(h.max()) - model.size[2])
            out.append({
                "object": name, "yaw_deg": deg, "captures": len(ours_yaw),
                "ours_yaw_err_deg_max": float(np.max(ours_yaw)), "thesis_yaw_err_deg_max": float(np.max(thesis_yaw)),
                "ours_height_err_mm_mean": 1e3 * float(np.mean(ours_h)),
                "thesis_height_err_mm_mean": 1e3 * float(np.mean(thesis_h)),
            })
    return out


def fusion_study(trials: int) -> dict:
    """Registration of head views (pan 0, -0.3, +0.3 rad) from guesses off by ~1 cm / 1 deg, and of PCL's
    three consecutive real frames (identity guesses): pose errors, residuals, and the boxes of the
    fused cloud against one view."""
    from scipy.spatial.transform import Rotation

    from optgrasp.perception.fusion import fuse_views, pose_error
    from optgrasp.perception.synthetic import head_camera_pose

    rows = []
    for trial in range(trials):
        rng = np.random.default_rng(500 + trial)
        layout = random_layout(rng, 4)
        views, truth, guesses = [], [], []
        for k, pan in enumerate((0.0, -0.3, 0.3)):
            T = head_camera_pose(pan, 0.85)
            views.append(make_scene(layout, camera_pose=T, rng=rng, frame="camera").cloud)
            truth.append(T)
            P = np.eye(4)
            if k:
                P[:3, :3] = Rotation.from_rotvec(rng.normal(0, np.radians(1.0), 3)).as_matrix()
                P[:3, 3] = rng.normal(0, 0.01, 3)
            guesses.append(T @ P)  # the error is about the camera, as from the head's encoders
        fused = fuse_views(views, guesses)
        errs = [pose_error(p, t) for p, t in zip(fused.poses[1:], truth[1:])]
        init = [pose_error(g, t) for g, t in zip(guesses[1:], truth[1:])]
        single = perceive(views[0].transform(truth[0])).objects
        merged = perceive(fused.cloud, plane_options={"height_range": (0.3, 1.5)}).objects
        def box_err(objs):
            out = []
            for o in layout:
                if objs:
                    d = min(objs, key=lambda q: np.hypot(q.box_centre[0] - o.x, q.box_centre[1] - o.y))
                    out.append((np.hypot(d.box_centre[0] - o.x, d.box_centre[1] - o.y),
                                float(np.abs(np.sort(d.extents[:2]) - np.sort(o.size[:2])).max())))
            return np.array(out)
        bs, bm = box_err(single), box_err(merged)
        rows.append({
            "trial": trial, "time_s": fused.time_s,
            "initial_mm": [1e3 * e[0] for e in init], "initial_deg": [float(np.degrees(e[1])) for e in init],
            "error_mm": [1e3 * e[0] for e in errs], "error_deg": [float(np.degrees(e[1])) for e in errs],
            "residual_mm": [1e3 * r for r in fused.residuals[1:]],
            "single_view_centre_mm": 1e3 * float(bs[:, 0].mean()), "fused_centre_mm": 1e3 * float(bm[:, 0].mean()),
            "single_view_footprint_err_mm": 1e3 * float(bs[:, 1].mean()),
            "fused_footprint_err_mm": 1e3 * float(bm[:, 1].mean()),
        })
    real = None
    frames = sorted((ROOT.parent / "shared" / "data" / "pcl").glob("frame_*.pcd"))
    if len(frames) == 3:
        fused = fuse_views([load_cloud(p) for p in frames])
        real = {"frames": [p.name for p in frames], "time_s": fused.time_s,
                "residual_mm": [1e3 * r for r in fused.residuals[1:]],
                "initial_residual_mm": [1e3 * r for r in fused.initial_residuals[1:]],
                "overlap": list(fused.overlaps[1:]),
                "motion_mm": [1e3 * pose_error(p, np.eye(4))[0] for p in fused.poses[1:]],
                "motion_deg": [float(np.degrees(pose_error(p, np.eye(4))[1])) for p in fused.poses[1:]]}
    return {"synthetic": rows, "real": real}


def _fold_error(a: float, b: float) -> float:
    d = (a - b) % np.pi
    return float(np.degrees(min(d, np.pi - d)))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="8 mOSD scenes, 3 synthetic scenes")
    ap.add_argument("--skip-sweep", action="store_true", help="only the budget and orientation sections")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "perception.json")
    args = ap.parse_args(argv)

    datasets = []
    if MOSD.is_dir():
        datasets.append(("mOSD", mosd_cases(8 if args.quick else None)))
    else:
        print(f"mOSD scenes not found in {MOSD}: real-data rows skipped", file=sys.stderr)
    datasets.append(("synthetic", synthetic_cases(3 if args.quick else 12)))
    datasets.append(("wall", hard_cases(2 if args.quick else 6)))

    for _, cases in datasets:  # warm-up (imports, caches)
        perceive(cases[0].cloud)

    results = []
    print(HEADER)
    for data, cases in datasets:
        n_obj = sum(len(c.objects) for c in cases)
        for k in () if args.skip_sweep else SWEEP:
            for method in ("thesis", "ours"):
                rows = [evaluate(c, method, k, seed) for seed, c in enumerate(cases)]
                s = summarise(rows)
                print(fmt(data, method, k, s, n_obj), flush=True)
                results.append({"data": data, "method": method, "iterations": k, **s,
                                "objects_total": n_obj, "scenes": [c.name for c in cases], "rows": rows})
    budget = {}
    print("\nbudget: perceive (ours, defaults), every scene 5 times after a warm-up run")
    print(f"{'data':<10} {'runs':>5} {'plane ms':>15} {'objects ms':>15} {'total ms':>15}")
    for data, cases in datasets:
        runs = []
        for c in cases:
            perceive(c.cloud)
            for _ in range(5):
                sc = perceive(c.cloud)
                runs.append((sc.time_plane, sc.time_objects, sc.time_total))
        t = 1e3 * np.array(runs)
        med, p95 = np.median(t, axis=0), np.percentile(t, 95, axis=0)
        budget[data] = {"runs": len(runs), "plane_ms_median": med[0], "plane_ms_p95": p95[0],
                        "objects_ms_median": med[1], "objects_ms_p95": p95[1],
                        "total_ms_median": med[2], "total_ms_p95": p95[2], "budget_ms_median": 20.0}
        print(f"{data:<10} {len(runs):>5} {med[0]:>7.1f}/{p95[0]:<7.1f} {med[1]:>7.1f}/{p95[1]:<7.1f} "
              f"{med[2]:>7.1f}/{p95[2]:<7.1f}  (budget 20 ms median)")
    print("\norientation and height on synthetic boxes (max yaw error, mean height error)")
    print(f"{'object':<16} {'yaw':>4} {'n':>3} {'ours deg':>9} {'thesis deg':>11} {'ours mm':>8} {'thesis mm':>10}")
    orient = orientation_study(2 if args.quick else 10)
    for r in orient:
        print(f"{r['object']:<16} {r['yaw_deg']:>4} {r['captures']:>3} {r['ours_yaw_err_deg_max']:>9.2f} "
              f"{r['thesis_yaw_err_deg_max']:>11.2f} {r['ours_height_err_mm_mean']:>8.1f} "
              f"{r['thesis_height_err_mm_mean']:>10.1f}")
    fusion = fusion_study(1 if args.quick else 4)
    print("\nfusion of three head views (guesses ~1 cm / 1 deg off at the camera): pose error after registration")
    print(f"{'trial':>5} {'guess mm':>14} {'error mm':>12} {'error deg':>12} {'resid mm':>11} "
          f"{'centre mm 1 view/fused':>23} {'footprint mm 1 view/fused':>26} {'time s':>7}")
    for r in fusion["synthetic"]:
        print(f"{r['trial']:>5} {r['initial_mm'][0]:>6.1f} {r['initial_mm'][1]:>6.1f} "
              f"{r['error_mm'][0]:>5.2f} {r['error_mm'][1]:>5.2f} {r['error_deg'][0]:>5.2f} {r['error_deg'][1]:>5.2f} "
              f"{r['residual_mm'][0]:>5.2f} {r['residual_mm'][1]:>5.2f} "
              f"{r['single_view_centre_mm']:>11.1f}/{r['fused_centre_mm']:<11.1f} "
              f"{r['single_view_footprint_err_mm']:>12.1f}/{r['fused_footprint_err_mm']:<13.1f} {r['time_s']:>7.2f}")
    if fusion["real"]:
        r = fusion["real"]
        print(f"PCL frames: residual {', '.join(f'{v:.2f}' for v in r['residual_mm'])} mm after registration "
              f"(identity guess: {', '.join(f'{v:.2f}' for v in r['initial_residual_mm'])} mm), overlap "
              f"{', '.join(f'{v:.3f}' for v in r['overlap'])}, motion {', '.join(f'{v:.1f}' for v in r['motion_mm'])} mm "
              f"/ {', '.join(f'{v:.2f}' for v in r['motion_deg'])} deg")
    print(f"thesis Table 6.1 (its own data): {THESIS['time_ms']} ms, inlier-count error "
          f"{THESIS['inlier_rel_error_pct']} % (previous Justina system {THESIS['previous_time_ms']} ms, "
          f"{THESIS['previous_inlier_rel_error_pct']} %)")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({
        "benchmark": "perception",
        "quick": args.quick,
        "machine": {"python": platform.python_version(), "platform": platform.platform(),
                    "processor": platform.processor()},
        "columns": {
            "k": "thesis: iterations; ours: cap on the adaptive iteration count",
            "plane ms": "median/p95 of the plane search",
            "total ms": "median/p95 of plane + objects + features (perceive)",
            "inl.err%": "mean |inliers - inliers of the reference plane| / reference (the thesis' metric)",
            "objects": "ground-truth objects matched by a detection with IoU >= 0.5 (detections)",
        },
        "thesis_table_6_1": THESIS,
        "results": results,
        "orientation": orient,
        "budget": budget,
        "fusion": fusion,
    }, indent=1))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
