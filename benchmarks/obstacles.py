"""Obstacle checks per arm configuration: voxel balls (collision.obstacles) against an OcTree.

A synthetic Kinect scene of three catalogue objects on the table in front of
Justina's right arm is perceived; the juice box is the target, the other two
objects and the unexplained points are the obstacles (voxels of 1 cm). The 15
collision shapes of the arm are checked at configurations along straight
joint-space lines from random in-limit configurations to configurations that
put the hand next to the objects:

* ``balls``: ``Obstacles.clearance`` on the whole batch of a line (the way the
  route and trajectory checks call it), horizon 0.10 m (exact values up to it);
* ``balls_margin``: the same asking only whether the 10 mm margin holds
  (horizon = margin, as ``ArmChecker`` does);
* ``octree`` (baseline): coal's distance of every shape to a ``coal.OcTree`` of
  each obstacle's points (same 1 cm resolution), one call per shape and obstacle.

Reported: time per configuration (median and p95 over the lines), and how far
each method's smallest clearance lies below the true clearance to the points
(both are conservative: balls by up to ``error_bound``, octree cells by up to a
cell's diagonal; coal's octree distance is 0 for any overlap, so it comes out
above a negative true clearance). Then the juice box's pick in the same scene:
``plan_grasp`` and the sampled checks of ``plan_motion`` without obstacles
(baseline) and with the scene's obstacles.

    PYTHONPATH=src python benchmarks/obstacles.py [--quick] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import coal
import numpy as np

from optgrasp.collision.geometry import arm_geometry
from optgrasp.collision.obstacles import OBSTACLE_MARGIN, Obstacles, scene_obstacles
from optgrasp.grasp.planner import plan_grasp
from optgrasp.ik.solve import solve_ik
from optgrasp.motion.trajectory import Waypoint, plan_motion
from optgrasp.perception import perceive
from optgrasp.perception.synthetic import make_scene, place
from optgrasp.perception.table import robot_table_prior, table_box
from optgrasp.profile import JUSTINA_READY
from optgrasp.robot import load_robot


def _scene(robot):
    objs = [place("juice box", 0.40, -0.25, 0.3), place("milk drink", 0.40, -0.12, 0.0),
            place("cereal box", 0.55, -0.35, 1.2)]
    sc = make_scene(objs, camera_pose=robot.camera_pose(-0.3, 0.85), rng=1)
    scene = perceive(sc.cloud, table_prior=robot_table_prior(robot))
    k = int(np.argmin([np.linalg.norm(o.centroid[:2] - [0.40, -0.25]) for o in scene.objects]))
    return scene, sc.cloud, k


def _near_configurations(robot, rng, n):
    """Configurations with the tool point among the objects (side approach, IK)."""
    out = []
    while len(out) < n:
        T = np.eye(4)
        T[:3, :3] = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
        T[:3, 3] = rng.uniform([0.28, -0.35, 0.78], [0.42, -0.08, 0.90])
        res = solve_ik(robot, T)
        if res.success:
            out.append(res.q)
    return np.array(out)


def _octrees(obstacles: Obstacles, scene, cloud, k, voxel):
    """One coal OcTree per obstacle, built from the same points."""
    from optgrasp.collision.obstacles import unexplained_points

    pts = [np.asarray(o.points, float) for i, o in enumerate(scene.objects) if i != k]
    extra = unexplained_points(cloud, scene, scene.objects[k])
    if extra.size:
        pts.append(extra)
    assert len(pts) == len(obstacles)
    return [coal.makeOctree(p, voxel) for p in pts], pts


def _octree_clearance(geom, poses, trees):
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    eye = coal.Transform3s()
    best = np.inf
    for T_shapes in poses:
        for s, T in zip(geom.shapes, T_shapes, strict=True):
            Ts = coal.Transform3s(T[:3, :3], T[:3, 3])
            for tree in trees:
                res.clear()
                best = min(best, coal.distance(s.geometry, Ts, tree, eye, req, res))
    return best


def _true_clearance(geom, poses, pts):
    """Brute force: coal's distance of each shape to a tiny sphere at every point."""
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    dot = coal.Sphere(1e-9)
    allp = np.vstack(pts)
    best = np.inf
    for T_shapes in poses:
        for s, T in zip(geom.shapes, T_shapes, strict=True):
            Ts = coal.Transform3s(T[:3, :3], T[:3, 3])
            near = allp[np.linalg.norm(allp - T[:3, 3], axis=1) < s.radius + 0.05]
            for p in near:
                res.clear()
                best = min(best, coal.distance(s.geometry, Ts, dot,
                                               coal.Transform3s(np.eye(3), p), req, res))
    return best


def _pick(robot, scene, cloud, k, obstacles, repeats):
    """Planning and check times (s) of the target's pick without and with ``obstacles``, from
    zero through the ready posture as ``pick`` does."""
    obj = scene.objects[k]
    table = table_box(scene.plane, cloud)
    ready = (Waypoint(np.array(JUSTINA_READY), "ready"),)
    plan_grasp(robot, obj, scene)  # warm: the compiled NLP
    out = {}
    for name, obs in (("none", Obstacles()), ("scene", obstacles)):
        grasp, check = [], []
        for _ in range(repeats):
            plan = plan_grasp(robot, obj, scene, obstacles=obs)
            grasp.append(plan.time_s)
            if plan.success:
                traj = plan_motion(robot, np.zeros(robot.nq), plan, table=table, target=obj,
                                   obstacles=obs, via=ready)
                check.append(traj.check_time_s)
        out[name] = {"plan_grasp_s": _stats(grasp), "success": bool(plan.success),
                     "label": plan.label, "trajectory": traj.status if plan.success else "",
                     "check_s": _stats(check) if check else None}
    return out


def _stats(x):
    x = np.asarray(x, float)
    return {"median": float(np.median(x)), "p95": float(np.percentile(x, 95)),
            "min": float(x.min()), "n": int(x.size)}


def run(lines: int, seed: int, repeats: int):
    robot = load_robot()
    geom = arm_geometry(robot)
    scene, cloud, k = _scene(robot)
    t0 = time.perf_counter()
    obstacles = scene_obstacles(scene, cloud, scene.objects[k])
    build = time.perf_counter() - t0
    trees, pts = _octrees(obstacles, scene, cloud, k, obstacles.items[0].voxel)
    rng = np.random.default_rng(seed)
    ends = _near_configurations(robot, rng, lines)
    starts = robot.random_q(lines, rng)
    times = {"balls": [], "balls_margin": [], "octree": []}
    below = {"balls": [], "octree": []}
    for qa, qb in zip(starts, ends, strict=True):
        Q = qa + np.linspace(0.0, 1.0, 50)[:, None] * (qb - qa)
        poses = geom.poses(Q)
        t = time.perf_counter()
        d_balls = obstacles.clearance(geom.shapes, poses)[0]
        times["balls"].append((time.perf_counter() - t) / len(Q))
        t = time.perf_counter()
        obstacles.clearance(geom.shapes, poses, horizon=OBSTACLE_MARGIN)
        times["balls_margin"].append((time.perf_counter() - t) / len(Q))
        t = time.perf_counter()
        d_tree = _octree_clearance(geom, poses, trees)
        times["octree"].append((time.perf_counter() - t) / len(Q))
        true = _true_clearance(geom, poses, pts)
        if true < 0.10:
            below["balls"].append(true - d_balls)
            below["octree"].append(true - d_tree)
    pick = _pick(robot, scene, cloud, k, obstacles, repeats)
    return {"pick": pick, "obstacles": list(obstacles.names), "balls": [o.centres.shape[0] for o in
                                                          obstacles.items],
            "error_bound_m": obstacles.error_bound, "build_s": build,
            "time_per_configuration_s": {m: _stats(v) for m, v in times.items()},
            "below_true_m": {m: _stats(v) for m, v in below.items() if v}}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short run (10 lines)")
    ap.add_argument("--lines", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="benchmarks/results/obstacles.json")
    args = ap.parse_args()
    out = run(10 if args.quick else args.lines, args.seed, 3 if args.quick else 10)
    print(f"obstacles: {out['obstacles']} ({out['balls']} balls, error bound "
          f"{out['error_bound_m'] * 1e3:.1f} mm, built in {out['build_s'] * 1e3:.1f} ms)")
    print(f"{'method':<14}{'median us/config':>18}{'p95 us/config':>16}"
          f"{'below true, median mm':>24}{'p95 mm':>9}{'min mm':>9}")
    for m, s in out["time_per_configuration_s"].items():
        b = out["below_true_m"].get(m)
        extra = (f"{b['median'] * 1e3:>24.2f}{b['p95'] * 1e3:>9.2f}{b['min'] * 1e3:>9.2f}" if b
                 else f"{'-':>24}{'-':>9}{'-':>9}")
        print(f"{m:<14}{s['median'] * 1e6:>18.1f}{s['p95'] * 1e6:>16.1f}{extra}")
    t = out["time_per_configuration_s"]
    print(f"octree / balls (median): {t['octree']['median'] / t['balls']['median']:.1f}x; "
          f"octree / balls_margin: {t['octree']['median'] / t['balls_margin']['median']:.1f}x")
    print(f"\n{'pick of the juice box':<22}{'plan_grasp med ms':>18}{'p95':>8}"
          f"{'motion checks med ms':>22}{'p95':>8}  grasp, trajectory")
    for name, r in out["pick"].items():
        g, c = r["plan_grasp_s"], r["check_s"]
        checks = f"{c['median'] * 1e3:>22.2f}{c['p95'] * 1e3:>8.2f}" if c else f"{'-':>30}"
        print(f"{'obstacles: ' + name:<22}{g['median'] * 1e3:>18.2f}{g['p95'] * 1e3:>8.2f}"
              f"{checks}  {r['label'] or 'none'}, {r['trajectory'] or '-'}")
    out["machine"] = platform.processor() or platform.machine()
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
