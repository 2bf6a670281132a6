"""Table plane and objects: the thesis' Algorithm 1/2 against the table-prior pipeline, side by
side.

Reproduces the thesis' Table 6.1 (RANSAC, t = 0.02 m, 1000 iterations: time and
relative error of the inlier count against a known table plane) and its
iteration sweep, on the mOSD learn scenes (real Kinect clouds with labels) and
on synthetic scenes (plus "wall" scenes where a wall and the floor fill
most of the view, the case the table prior is for). For every setting and both methods: median
and p95 time of the plane search and of the whole perception step (plane + objects +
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
from optgrasp.perception import PointCloud, load_cloud, perceive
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


def random_layout(rng: np.random.Generator, count: int,
                  x_range: tuple[float, float] = (0.45, 0.95)) -> list:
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
    """The head tilted up (0.45 rad): a wall at x = 1.25 m and the floor fill three quarters of the
    view."""
    from optgrasp.perception.synthetic import Table, head_camera_pose

    cases = []
    for i in range(count):
        rng = np.random.default_rng(200 + i)
        # the head looks far: the table is in view from x = 0.68 m on
        scene = make_scene(random_layout(rng, 3, (0.78, 0.92)), Table(x_range=(0.3, 1.0)),
                           camera_pose=head_camera_pose(0.0, 0.45), wall_x=1.25, rng=rng)
        lab = scene.labels
        cases.append(Case(f"wall{i}", scene.cloud, lab == 1,
                          [lab == 20 + 10 * k for k in range(len(scene.objects))]))
    return cases


def evaluate(case: Case, method: str, iterations: int, seed: int) -> dict:
    if method == "thesis":
        kw = {"plane_method": "thesis", "object_method": "thesis",
              "plane_options": {"iterations": iterations, "rng": seed}}
    else:
        kw = {"plane_options": {"max_iterations": iterations, "rng": seed}}
    t0 = time.perf_counter()
    try:
        scene = perceive(case.cloud, **kw)
    except NoTableFound:
        return {"found": False, "time_total": time.perf_counter() - t0}
    plane = scene.plane
    inl = plane.inliers
    masks = [o.mask(case.cloud.shape) for o in scene.objects]
    matched = sum(
        max(((g & m).sum() / (g | m).sum() for m in masks), default=0.0) >= 0.5
        for g in case.objects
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
        "plane_ms_median": 1e3 * float(np.median(tp)),
        "plane_ms_p95": 1e3 * float(np.percentile(tp, 95)),
        "total_ms_median": 1e3 * float(np.median(tt)),
        "total_ms_p95": 1e3 * float(np.percentile(tt, 95)),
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
          f"{'total ms':>15} {'IoU mean/min':>13} {'angle med/max':>14} {'inl.err%':>8} "
          f"{'objects':>12}")


def fmt(data: str, method: str, k: int, s: dict, n_obj_total: int) -> str:
    return (f"{data:<10} {method:<7} {k:>5} {s['found']:>3}/{s['runs']:<2} "
            f"{s['iterations_median']:>6.0f} "
            f"{s['plane_ms_median']:>7.1f}/{s['plane_ms_p95']:<7.1f} "
            f"{s['total_ms_median']:>7.1f}/{s['total_ms_p95']:<7.1f} "
            f"{s['iou_mean']:>6.3f}/{s['iou_min']:<6.3f} "
            f"{s['angle_deg_median']:>6.2f}/{s['angle_deg_max']:<7.2f} "
            f"{s['inlier_rel_err_pct_mean']:>8.2f} "
            f"{s['objects_matched']:>4}/{n_obj_total:<3}({s['objects_found']})")


def orientation_study(captures: int) -> list[dict]:
    """Boxes at 0, 45 and 90 deg: yaw and height error of ours (minimum-area rectangle, mean-shift
    top) against the thesis (PCA major axis folded as in its measurement; height = highest
    point)."""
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
                "ours_yaw_err_deg_max": float(np.max(ours_yaw)),
                "thesis_yaw_err_deg_max": float(np.max(thesis_yaw)),
                "ours_height_err_mm_mean": 1e3 * float(np.mean(ours_h)),
                "thesis_height_err_mm_mean": 1e3 * float(np.mean(thesis_h)),
            })
    return out


def fusion_study(trials: int) -> dict:
    """Registration of head views (pan 0, -0.3, +0.3 rad) from guesses off by ~1 cm / 1 deg, and of
    PCL's three consecutive real frames (identity guesses): pose errors, residuals, and the boxes
    of the fused cloud against one view."""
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
        errs = [pose_error(p, t) for p, t in zip(fused.poses[1:], truth[1:], strict=True)]
        init = [pose_error(g, t) for g, t in zip(guesses[1:], truth[1:], strict=True)]
        single = perceive(views[0].transform(truth[0])).objects
        merged = perceive(fused.cloud, plane_options={"height_range": (0.3, 1.5)}).objects
        def box_err(objs, layout=layout):
            out = []
            for o in layout:
                if objs:
                    d = min(objs, key=lambda q: np.hypot(q.box_centre[0] - o.x,
                                                         q.box_centre[1] - o.y))
                    out.append((np.hypot(d.box_centre[0] - o.x, d.box_centre[1] - o.y),
                                float(np.abs(np.sort(d.extents[:2]) - np.sort(o.size[:2])).max())))
            return np.array(out)
        bs, bm = box_err(single), box_err(merged)
        rows.append({
            "trial": trial, "time_s": fused.time_s,
            "initial_mm": [1e3 * e[0] for e in init],
            "initial_deg": [float(np.degrees(e[1])) for e in init],
            "error_mm": [1e3 * e[0] for e in errs],
            "error_deg": [float(np.degrees(e[1])) for e in errs],
            "residual_mm": [1e3 * r for r in fused.residuals[1:]],
            "single_view_centre_mm": 1e3 * float(bs[:, 0].mean()),
            "fused_centre_mm": 1e3 * float(bm[:, 0].mean()),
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
                "motion_deg": [float(np.degrees(pose_error(p, np.eye(4))[1]))
                               for p in fused.poses[1:]]}
    return {"synthetic": rows, "real": real}


def _machine() -> dict:
    return {"python": platform.python_version(), "platform": platform.platform(),
            "processor": platform.processor()}


def _jsonable(value):
    if isinstance(value, (np.integer, np.floating)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _fold_error(a: float, b: float) -> float:
    d = (a - b) % np.pi
    return float(np.degrees(min(d, np.pi - d)))


# -- clutter, rooms and Open3D ------------------------------------------------------------------

def _o3d():
    try:
        import open3d as o3d
    except ImportError:
        return None
    return o3d


def open3d_perceive(cloud, o3d, eps: float = 0.02, min_points: int = 10, min_cluster: int = 150):
    """What a user would pick instead: Open3D segment_plane(0.02, 3, 1000), then cluster_dbscan on
    the points above it. Returns (plane inlier mask, object masks, plane s, total s)."""
    idx = cloud.valid_indices
    pts = cloud.flat[idx].astype(np.float64)
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    t0 = time.perf_counter()
    model, inl = pc.segment_plane(0.02, 3, 1000)
    t1 = time.perf_counter()
    n, d = np.asarray(model[:3]), float(model[3])
    # the normal up: +z in the base frame, toward the camera (at the origin, distance d) otherwise
    if (n[2] < 0) if cloud.frame == "base" else (d < 0):
        n, d = -n, -d
    h = pts @ n + d
    rest = np.flatnonzero((h > 0.015) & (h < 0.5))
    masks = []
    if rest.size:
        sub = pc.select_by_index(rest.tolist())
        lab = np.asarray(sub.cluster_dbscan(eps, min_points))
        for k in range(lab.max() + 1 if lab.size else 0):
            members = rest[lab == k]
            if members.size >= min_cluster:
                m = np.zeros(cloud.size, dtype=bool)
                m[idx[members]] = True
                masks.append(m.reshape(cloud.shape))
    t2 = time.perf_counter()
    table = np.zeros(cloud.size, dtype=bool)
    table[idx[np.asarray(inl, dtype=np.int64)]] = True
    return table.reshape(cloud.shape), masks, t1 - t0, t2 - t0


def match_counts(truth: list[np.ndarray], found: list[np.ndarray]) -> tuple[int, int, int]:
    """(true positives, false positives, false negatives) at mask IoU >= 0.5."""
    if not truth or not found:
        return 0, len(found), len(truth)
    iou = np.array([[(g & m).sum() / max((g | m).sum(), 1) for m in found] for g in truth])
    hit = iou >= 0.5
    tp = int(hit.any(axis=1).sum())
    return tp, len(found) - int(hit.any(axis=0).sum()), len(truth) - tp


def prf(tp: int, fp: int, fn: int) -> tuple[float, float, float]:
    p = tp / (tp + fp) if tp + fp else 0.0
    r = tp / (tp + fn) if tp + fn else 0.0
    return p, r, (2 * p * r / (p + r) if p + r else 0.0)


def mosd_comparison(cases: list[Case], repeats: int) -> dict:
    """Ours and Open3D on the mOSD scenes: table IoU, object P/R/F1, times (medians of ``repeats``
    interleaved runs per scene) and ours / Open3D plane-only."""
    o3d = _o3d()
    rows = {"ours": [], "open3d": []}
    for c in cases:
        t_ours, t_o3d_plane, t_o3d_total = [], [], []
        for _ in range(repeats):
            # a new cloud each run: nothing perceive computes (the valid mask) is cached from the
            # run before
            fresh = PointCloud(points=c.cloud.points, frame=c.cloud.frame, colors=c.cloud.colors)
            t0 = time.perf_counter()
            scene = perceive(fresh)
            t_ours.append(time.perf_counter() - t0)
            if o3d is not None:
                table, masks, tp_, tt_ = open3d_perceive(c.cloud, o3d)
                t_o3d_plane.append(tp_)
                t_o3d_total.append(tt_)
        inl = scene.plane.inliers
        rows["ours"].append({"iou": float((inl & c.table).sum() / (inl | c.table).sum()),
                             "counts": match_counts(c.objects, [o.mask(c.cloud.shape)
                                                                for o in scene.objects]),
                             "time": float(np.median(t_ours))})
        if o3d is not None:
            rows["open3d"].append({"iou": float((table & c.table).sum() / (table | c.table).sum()),
                                   "counts": match_counts(c.objects, masks),
                                   "time": float(np.median(t_o3d_total)),
                                   "time_plane": float(np.median(t_o3d_plane))})
    out = {}
    for method, rs in rows.items():
        if not rs:
            continue
        tp, fp, fn = (int(sum(r["counts"][i] for r in rs)) for i in range(3))
        p, r, f1 = prf(tp, fp, fn)
        t = np.array([x["time"] for x in rs])
        out[method] = {"scenes": len(rs), "iou_mean": float(np.mean([x["iou"] for x in rs])),
                       "iou_min": float(np.min([x["iou"] for x in rs])),
                       "tp": tp, "fp": fp, "fn": fn,
                       "precision": p, "recall": r, "f1": f1,
                       "ms_median": 1e3 * float(np.median(t)),
                       "ms_p95": 1e3 * float(np.percentile(t, 95)),
                       "per_scene": rs}
    if "open3d" in out:
        tpl = np.array([x["time_plane"] for x in rows["open3d"]])
        out["open3d_plane_ms_median"] = 1e3 * float(np.median(tpl))
        out["open3d_plane_ms_p95"] = 1e3 * float(np.percentile(tpl, 95))
        for method in ("ours", "open3d"):
            out[method]["ratio_to_open3d_plane"] = (out[method]["ms_median"]
                                                    / out["open3d_plane_ms_median"])
    return out


def room_scenes(count: int) -> list:
    """A 0.6 x 0.9 m table at 0.6-0.9 m with the floor around it in view (head tilted up,
    panned)."""
    from optgrasp.perception.synthetic import Table, head_camera_pose

    out = []
    for i in range(count):
        rng = np.random.default_rng(300 + i)
        h = float(rng.uniform(0.6, 0.9))
        tilt, pan = float(rng.uniform(0.4, 0.6)), float(rng.uniform(-0.3, 0.3))
        objs = random_layout(rng, int(rng.integers(1, 3)), (0.72, 0.9))
        objs = [o for o in objs if abs(o.y) < 0.3]
        scene = make_scene(objs, Table(h, (0.45, 1.05), (-0.45, 0.45)),
                           camera_pose=head_camera_pose(pan, tilt), rng=rng)
        out.append(("floor-in-view", scene))
    return out


def clutter_scenes(count: int) -> list:
    """Tall objects in front hiding the table, rows of touching boxes, stacks (box on box, book on
    box)."""
    from optgrasp.perception.synthetic import SceneObject

    out = []
    for i in range(count):
        rng = np.random.default_rng(400 + i)
        kind = ("tall-front", "touching-row", "stack")[i % 3]
        if kind == "tall-front":
            objs = [place("cereal box", 0.50, -0.15 + 0.3 * k, float(rng.uniform(-0.3, 0.3)))
                    for k in range(2)]
            objs += [place(str(rng.choice(["juice box", "milk drink", "game controller"])), 0.72,
                           -0.25 + 0.2 * k, float(rng.uniform(0, np.pi))) for k in range(3)]
        elif kind == "touching-row":
            objs, y = [], -0.25
            for k in range(4):  # side by side along y, faces touching
                L, W, H = rng.uniform(0.08, 0.14), rng.uniform(0.05, 0.08), rng.uniform(0.06, 0.2)
                objs.append(SceneObject(f"box{k}", "box", (L, W, H), 0.62, y + W / 2))
                y += W
        else:
            objs = []
            for k, y in enumerate((-0.2, 0.05, 0.28)):
                L, W, H = rng.uniform(0.14, 0.22), rng.uniform(0.1, 0.16), rng.uniform(0.05, 0.12)
                yaw = float(rng.uniform(-0.5, 0.5))
                objs.append(SceneObject(f"base{k}", "box", (L, W, H), 0.62, y, yaw))
                l2, w2, h2 = (rng.uniform(0.08, 0.7 * L), rng.uniform(0.05, 0.8 * W),
                              rng.uniform(0.02, 0.12))
                objs.append(SceneObject(f"top{k}", "box", (l2, w2, h2), 0.62, y,
                                        yaw + float(rng.uniform(-0.4, 0.4)), z=0.75 + H))
        out.append((kind, make_scene(objs, rng=rng)))
    return out


def box_errors(scene, found) -> list[dict]:
    """Per true object: the best-matching detection's box centre error (m) and worst extent error
    (m)."""
    out = []
    masks = [o.mask(scene.labels.shape) for o in found]
    for k, (obj, pose) in enumerate(zip(scene.objects, scene.poses, strict=True)):
        gt = scene.labels == 20 + 10 * k
        if gt.sum() < 150:  # hidden: not expected
            continue
        ious = [(gt & m).sum() / (gt | m).sum() for m in masks]
        j = int(np.argmax(ious)) if ious else -1
        if j < 0 or ious[j] < 0.5:
            out.append({"found": False})
            continue
        d = found[j]
        ext = np.abs(np.sort(d.extents[:2]) - np.sort(obj.size[:2])).max()
        out.append({"found": True, "centre": float(np.linalg.norm(d.box_centre - pose[:3, 3])),
                    "extent": float(max(ext, abs(d.extents[2] - obj.size[2])))})
    return out


def synthetic_study(count: int) -> dict:
    """Floor-in-view and clutter scenes: table chosen, boxes against the truth, ours and Open3D."""
    res: dict = {}
    for kind, scene in room_scenes(count) + clutter_scenes(count):
        r = res.setdefault(kind, {"scenes": 0, "table_ok": 0, "objects": 0, "boxes_ok": 0,
                                  "found": 0, "centre_mm": [], "extent_mm": []})
        r["scenes"] += 1
        try:
            found = perceive(scene.cloud)
        except NoTableFound:
            continue
        r["table_ok"] += int(abs(-found.plane.offset - scene.table.height) < 0.02)
        for e in box_errors(scene, found.objects):
            r["objects"] += 1
            if e["found"]:
                r["found"] += 1
                r["centre_mm"].append(1e3 * e["centre"])
                r["extent_mm"].append(1e3 * e["extent"])
                r["boxes_ok"] += int(e["centre"] <= 0.02 and e["extent"] <= 0.015)
    return res


def print_clutter(mosd: dict | None, synth: dict) -> None:
    if mosd:
        print("\nmOSD learn: ours (perceive) against Open3D segment_plane(0.02, 3, 1000) + "
              "cluster_dbscan(0.02, 10), same run; times are medians of interleaved repeats per "
              "scene")
        print(f"{'method':<8} {'scenes':>6} {'table IoU mean/min':>19} {'P':>6} {'R':>6} {'F1':>6} "
              f"{'TP/FP/FN':>11} {'ms med/p95':>13} {'/ O3D plane':>11}")
        for m in ("ours", "open3d"):
            if m not in mosd:
                continue
            s = mosd[m]
            print(f"{m:<8} {s['scenes']:>6} {s['iou_mean']:>10.3f}/{s['iou_min']:<8.3f} "
                  f"{s['precision']:>6.3f} "
                  f"{s['recall']:>6.3f} {s['f1']:>6.3f} {s['tp']:>4}/{s['fp']:>2}/{s['fn']:<3} "
                  f"{s['ms_median']:>6.1f}/{s['ms_p95']:<6.1f} "
                  f"{s.get('ratio_to_open3d_plane', float('nan')):>10.2f}x")
        if "open3d_plane_ms_median" in mosd:
            print(f"Open3D segment_plane alone: {mosd['open3d_plane_ms_median']:.1f}/"
                  f"{mosd['open3d_plane_ms_p95']:.1f} ms med/p95")
    print("\nsynthetic rooms and clutter (ours): table chosen; boxes with centre <= 20 mm and "
          "extents <= 15 mm")
    print(f"{'scenes':<14} {'n':>3} {'table':>7} {'objects found':>14} {'boxes ok':>10} "
          f"{'centre mm med/max':>18} {'extent mm med/max':>18}")
    for kind, r in synth.items():
        c, e = np.array(r["centre_mm"] or [np.nan]), np.array(r["extent_mm"] or [np.nan])
        print(f"{kind:<14} {r['scenes']:>3} {r['table_ok']:>3}/{r['scenes']:<3} "
              f"{r['found']:>6}/{r['objects']:<7} "
              f"{r['boxes_ok']:>4}/{r['objects']:<5} {np.median(c):>8.1f}/{np.max(c):<9.1f} "
              f"{np.median(e):>8.1f}/{np.max(e):<9.1f}")
    tot = sum(r["objects"] for k, r in synth.items() if k != "floor-in-view")
    ok = sum(r["boxes_ok"] for k, r in synth.items() if k != "floor-in-view")
    print(f"clutter boxes within 20 mm / 15 mm: {ok}/{tot} = {100 * ok / max(tot, 1):.1f} %")


def clutter_section(quick: bool) -> dict:
    cases = mosd_cases(8 if quick else None) if MOSD.is_dir() else []
    if cases:
        perceive(cases[0].cloud)
    mosd = mosd_comparison(cases, 1 if quick else 3) if cases else None
    synth = synthetic_study(3 if quick else 12)
    print_clutter(mosd, synth)
    return {"mosd": mosd, "synthetic": synth}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="8 mOSD scenes, 3 synthetic scenes")
    ap.add_argument("--skip-sweep", action="store_true",
                    help="only the budget and orientation sections")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "perception.json")
    ap.add_argument("--clutter-only", action="store_true",
                    help="only the clutter section (mOSD against Open3D, synthetic rooms and "
                         "clutter)")
    args = ap.parse_args(argv)
    if args.clutter_only:
        clutter = clutter_section(args.quick)
        out = (args.out.with_name("perception_clutter.json") if args.out.name == "perception.json"
               else args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps({"benchmark": "perception clutter", "quick": args.quick,
                                   "machine": _machine(), "clutter": clutter},
                                  indent=1, default=_jsonable))
        print(f"wrote {out}")
        return 0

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
                                "objects_total": n_obj, "scenes": [c.name for c in cases],
                                "rows": rows})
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
        print(f"{data:<10} {len(runs):>5} {med[0]:>7.1f}/{p95[0]:<7.1f} "
              f"{med[1]:>7.1f}/{p95[1]:<7.1f} "
              f"{med[2]:>7.1f}/{p95[2]:<7.1f}  (budget 20 ms median)")
    print("\norientation and height on synthetic boxes (max yaw error, mean height error)")
    print(f"{'object':<16} {'yaw':>4} {'n':>3} {'ours deg':>9} {'thesis deg':>11} {'ours mm':>8} "
          f"{'thesis mm':>10}")
    orient = orientation_study(2 if args.quick else 10)
    for r in orient:
        print(f"{r['object']:<16} {r['yaw_deg']:>4} {r['captures']:>3} "
              f"{r['ours_yaw_err_deg_max']:>9.2f} "
              f"{r['thesis_yaw_err_deg_max']:>11.2f} {r['ours_height_err_mm_mean']:>8.1f} "
              f"{r['thesis_height_err_mm_mean']:>10.1f}")
    fusion = fusion_study(1 if args.quick else 4)
    print("\nfusion of three head views (guesses ~1 cm / 1 deg off at the camera): pose error "
          "after registration")
    print(f"{'trial':>5} {'guess mm':>14} {'error mm':>12} {'error deg':>12} {'resid mm':>11} "
          f"{'centre mm 1 view/fused':>23} {'footprint mm 1 view/fused':>26} {'time s':>7}")
    for r in fusion["synthetic"]:
        print(f"{r['trial']:>5} {r['initial_mm'][0]:>6.1f} {r['initial_mm'][1]:>6.1f} "
              f"{r['error_mm'][0]:>5.2f} {r['error_mm'][1]:>5.2f} "
              f"{r['error_deg'][0]:>5.2f} {r['error_deg'][1]:>5.2f} "
              f"{r['residual_mm'][0]:>5.2f} {r['residual_mm'][1]:>5.2f} "
              f"{r['single_view_centre_mm']:>11.1f}/{r['fused_centre_mm']:<11.1f} "
              f"{r['single_view_footprint_err_mm']:>12.1f}/{r['fused_footprint_err_mm']:<13.1f} "
              f"{r['time_s']:>7.2f}")
    if fusion["real"]:
        r = fusion["real"]
        print(f"PCL frames: residual {', '.join(f'{v:.2f}' for v in r['residual_mm'])} mm after "
              "registration "
              f"(identity guess: {', '.join(f'{v:.2f}' for v in r['initial_residual_mm'])} mm), "
              "overlap "
              f"{', '.join(f'{v:.3f}' for v in r['overlap'])}, "
              f"motion {', '.join(f'{v:.1f}' for v in r['motion_mm'])} mm "
              f"/ {', '.join(f'{v:.2f}' for v in r['motion_deg'])} deg")
    print(f"thesis Table 6.1 (its own data): {THESIS['time_ms']} ms, inlier-count error "
          f"{THESIS['inlier_rel_error_pct']} % "
          f"(previous Justina system {THESIS['previous_time_ms']} ms, "
          f"{THESIS['previous_inlier_rel_error_pct']} %)")
    clutter = clutter_section(args.quick)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({
        "benchmark": "perception",
        "quick": args.quick,
        "machine": _machine(),
        "columns": {
            "k": "thesis: iterations; ours: cap on the adaptive iteration count",
            "plane ms": "median/p95 of the plane search",
            "total ms": "median/p95 of plane + objects + features (perceive)",
            "inl.err%": "mean |inliers - inliers of the reference plane| / reference "
                        "(the thesis' metric)",
            "objects": "ground-truth objects matched by a detection with IoU >= 0.5 (detections)",
        },
        "thesis_table_6_1": THESIS,
        "results": results,
        "orientation": orient,
        "budget": budget,
        "fusion": fusion,
        "clutter": clutter,
    }, indent=1, default=_jsonable))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
