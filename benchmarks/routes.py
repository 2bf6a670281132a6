"""Route search problems, the searches compared on them and an independent check of each route.

Problems (joint-space, Justina's right arm, a table box and an object box):

* ``test scene``: the ready posture to the top-down pre-grasp of
  ``tests/motion/test_route.py`` (the straight line sweeps the hand ~65 mm under
  the table top), once per seed;
* ``random``: uniform in-limit pairs of configurations clear of the table box
  and of a 6 x 6 x 10 cm object box on it, whose straight line is not clear;
* ``random tall``: the same with a 12 x 12 x 40 cm box in front of the arm.

Searches: the hand-written RRT-Connect (``baselines/rrt_connect.py``, greedy
shortcut) and ``find_route`` with OMPL's RRTConnect, with the default vertex
reduction and with OMPL's whole ``simplifySolution``. Each returned route is
checked again outside the searches: pinocchio places the URDF's collision
geometry along the route at most 0.01 rad apart per joint and coal measures each
arm shape's distance to the two boxes; a route counts as clear when no shape
touches either box (the searches keep 3-10 mm margins, the check asks for contact
only).
"""

from __future__ import annotations

import time

import coal
import numpy as np
import pinocchio as pin
from baselines.rrt_connect import BaselineSettings, find_route_rrt

from optgrasp.motion.route import RouteSettings, find_route, route_checker
from optgrasp.motion.settings import MotionSettings

TABLE = (np.array([[1, 0, 0, 0.70], [0, 1, 0, -0.20], [0, 0, 1, 0.73], [0, 0, 0, 1.0]]),
         np.array([0.60, 1.00, 0.04]))
OBJECT = (np.array([[1, 0, 0, 0.45], [0, 1, 0, -0.25], [0, 0, 1, 0.80], [0, 0, 0, 1.0]]),
          np.array([0.06, 0.06, 0.10]))
#: a 12 x 12 x 40 cm box on the table beside the small one's place: fewer ways around
TALL = (np.array([[1, 0, 0, 0.42], [0, 1, 0, -0.30], [0, 0, 1, 0.95], [0, 0, 0, 1.0]]),
        np.array([0.12, 0.12, 0.40]))
Q_READY = np.array([-0.9, 0.2, 0.3, 2.0, 0.0, 0.5, 0.0])
Q_TOP = np.array([1.405, 0.235, -0.074, -0.523, 0.143, -1.152, -0.002])


def problems(robot, n_random: int, n_seeds: int, rng: np.random.Generator) -> list[dict]:
    """The route problems: the test scene ``n_seeds`` times, then ``n_random`` random pairs
    with the small object and as many with the tall one."""
    out = [{"kind": "test scene", "a": Q_READY, "b": Q_TOP, "table": TABLE, "target": None,
            "seed": s} for s in range(n_seeds)]
    for kind, target in (("random", OBJECT), ("random tall", TALL)):
        checker = route_checker(robot, table=TABLE, target=target, motion=MotionSettings(),
                                resolution=0.005)
        free = [q for q in robot.random_q(40 * max(n_random, 1), rng)
                if checker.clear(q[None])]
        k = found = 0
        while found < n_random and k + 1 < len(free):
            a, b = free[k], free[k + 1]
            k += 2
            if not checker.line(a, b):
                out.append({"kind": kind, "a": a, "b": b, "table": TABLE, "target": target,
                            "seed": k})
                found += 1
    return out


SEARCHES = {
    "hand-written RRT-Connect": lambda robot, p: find_route_rrt(
        robot, p["a"], p["b"], table=p["table"], target=p["target"],
        settings=BaselineSettings(seed=p["seed"])),
    "OMPL RRTConnect + reduce": lambda robot, p: find_route(
        robot, p["a"], p["b"], table=p["table"], target=p["target"],
        settings=RouteSettings(seed=p["seed"])),
    "OMPL RRTConnect + simplifySolution": lambda robot, p: find_route(
        robot, p["a"], p["b"], table=p["table"], target=p["target"],
        settings=RouteSettings(seed=p["seed"], simplify="full")),
}


class RouteOracle:
    """Contact of the URDF's arm shapes with the boxes along a route (pinocchio + coal)."""

    def __init__(self, robot):
        self.robot, self.model = robot, robot.full_model
        self.geom = pin.buildGeomFromUrdf(self.model, str(robot.urdf), pin.COLLISION)
        prefix = f"{robot.arm}_"
        self.arm = [i for i, go in enumerate(self.geom.geometryObjects)
                    if self.model.frames[go.parentFrame].name.startswith(
                        (prefix + "arm_link", prefix + "finger"))]
        self.data, self.gdata = self.model.createData(), self.geom.createData()
        self.idx = [self.model.joints[self.model.getJointId(n)].idx_q for n in robot.joint_names]
        self.req, self.res = coal.DistanceRequest(), coal.DistanceResult()

    def min_distance(self, path: list, boxes: list) -> float:
        """Smallest distance (m) of any arm shape to any box along the polyline ``path``."""
        objs = [(coal.Box(*e), coal.Transform3s(F[:3, :3], F[:3, 3])) for F, e in boxes]
        q_full = pin.neutral(self.model)
        best = np.inf
        for qa, qb in zip(path[:-1], path[1:], strict=True):
            n = int(np.ceil(np.max(np.abs(qb - qa)) / 0.01)) + 1
            for s in np.linspace(0.0, 1.0, n + 1):
                q_full[self.idx] = qa + s * (qb - qa)
                pin.updateGeometryPlacements(self.model, self.data, self.geom, self.gdata,
                                             q_full)
                for i in self.arm:
                    M = self.gdata.oMg[i]
                    T = coal.Transform3s(M.rotation, M.translation)
                    g = self.geom.geometryObjects[i].geometry
                    for box, Tb in objs:
                        self.res.clear()
                        best = min(best, coal.distance(g, T, box, Tb, self.req, self.res))
        return float(best)


def compare(robot, n_random: int, n_seeds: int, seed: int) -> dict:
    """Every search on every problem, the searches taking turns on each problem (so that
    the machine's load falls on all alike): per search and problem kind, success (the
    search's word and the oracle's), times (s), path lengths (rad) and via counts."""
    probs = problems(robot, n_random, n_seeds, np.random.default_rng(seed))
    oracle = RouteOracle(robot)
    rows: dict = {name: {} for name in SEARCHES}
    for search in SEARCHES.values():
        search(robot, probs[0])  # warm-up
    for p in probs:
        for name, search in SEARCHES.items():
            t0 = time.perf_counter()
            r = search(robot, p)
            dt = time.perf_counter() - t0
            row = rows[name].setdefault(p["kind"], {
                "n": 0, "found": 0, "clear": 0, "time_s": [], "length": [], "vias": []})
            row["n"] += 1
            row["time_s"].append(dt)
            if r.success:
                path = [p["a"], *r.vias, p["b"]]
                boxes = [p["table"]] + ([p["target"]] if p["target"] is not None else [])
                row["found"] += 1
                row["clear"] += oracle.min_distance(path, boxes) >= 0.0
                row["length"].append(float(sum(np.linalg.norm(b - a) for a, b in
                                               zip(path[:-1], path[1:], strict=True))))
                row["vias"].append(len(r.vias))
    kinds = dict.fromkeys(p["kind"] for p in probs)
    return {"problems": {k: sum(p["kind"] == k for p in probs) for k in kinds}, "rows": rows}


def print_table(result: dict) -> None:
    print(f"\nroute search, same problems and seeds ({result['problems']})")
    head = (f"{'search':36s} {'problems':12s} {'found':>7s} {'clear':>7s} {'t med s':>8s} "
            f"{'t p95 s':>8s} {'len med':>8s} {'vias med':>8s}")
    print(head)
    for name, kinds in result["rows"].items():
        for kind, r in kinds.items():
            t = np.array(r["time_s"])
            length = np.median(r["length"]) if r["length"] else float("nan")
            vias = np.median(r["vias"]) if r["vias"] else float("nan")
            print(f"{name:36s} {kind:12s} {r['found'] / r['n']:7.1%} {r['clear'] / r['n']:7.1%} "
                  f"{np.median(t):8.3f} {np.percentile(t, 95):8.3f} {length:8.3f} {vias:8.1f}")
    print("found: the search says success; clear: the route touches neither box when pinocchio "
          "+ coal check it 0.01 rad apart; len: joint-space path length (rad)")


def summary(result: dict) -> dict:
    """JSON-ready statistics of :func:`compare`'s result."""
    out = {}
    for name, kinds in result["rows"].items():
        for kind, r in kinds.items():
            t = np.array(r["time_s"])
            out.setdefault(name, {})[kind] = {
                "n": r["n"], "found_rate": r["found"] / r["n"], "clear_rate": r["clear"] / r["n"],
                "time_s": {"median": float(np.median(t)), "p95": float(np.percentile(t, 95)),
                           "max": float(t.max())},
                "length_rad_median": float(np.median(r["length"])) if r["length"] else None,
                "vias_median": float(np.median(r["vias"])) if r["vias"] else None}
    return {"problems": result["problems"], "searches": out}
