"""The hand-written RRT-Connect route search that ``find_route`` used before OMPL.

Kept as the baseline of ``benchmarks/trajectory.py`` only: two trees grown from
the ends with steps of at most ``step`` rad (Euclidean in joint space), a
``goal_bias`` chance of growing toward the other tree's root, then a greedy
shortcut (from each kept configuration to the farthest one it sees). It checks
configurations and lines with the package's own checker, so the two searches
differ only in the search.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from optgrasp.collision.checker import ArmChecker
from optgrasp.motion.route import route_checker
from optgrasp.motion.settings import MotionSettings


@dataclass(frozen=True)
class BaselineSettings:
    step: float = 0.5
    resolution: float = 0.005
    max_nodes: int = 2000
    goal_bias: float = 0.1
    seed: int = 0


@dataclass(frozen=True)
class BaselineRoute:
    vias: NDArray[np.float64]
    success: bool
    message: str
    nodes: int
    lines: int
    time_s: float


class _Tree:
    def __init__(self, root: NDArray[np.float64], capacity: int):
        self.q = np.empty((capacity, root.size))
        self.parent = np.full(capacity, -1)
        self.q[0], self.n = root, 1

    def nearest(self, q: NDArray[np.float64]) -> int:
        return int(np.argmin(np.sum((self.q[:self.n] - q) ** 2, axis=1)))

    def add(self, q: NDArray[np.float64], parent: int) -> int:
        self.q[self.n], self.parent[self.n] = q, parent
        self.n += 1
        return self.n - 1

    def path_to_root(self, k: int) -> list[NDArray[np.float64]]:
        out = []
        while k >= 0:
            out.append(self.q[k])
            k = self.parent[k]
        return out


def _toward(q_from, q_to, step):
    d = q_to - q_from
    dist = float(np.linalg.norm(d))
    return (q_to, True) if dist <= step else (q_from + d * (step / dist), False)


def _connect(tree: _Tree, q, checker: ArmChecker, step: float, capacity: int) -> int | None:
    k = tree.nearest(q)
    while tree.n < capacity:
        q_next, reached = _toward(tree.q[k], q, step)
        if not checker.line(tree.q[k], q_next):
            return None
        k = tree.add(q_next, k)
        if reached:
            return k
    return None


def _shortcut(path, checker: ArmChecker):
    out, i = [path[0]], 0
    while i < len(path) - 1:
        j = len(path) - 1
        while j > i + 1 and not checker.line(path[i], path[j]):
            j -= 1
        out.append(path[j])
        i = j
    return out


def find_route_rrt(robot, q_from, q_to, *, table=None, target=None,
                   motion: MotionSettings | None = None,
                   settings: BaselineSettings | None = None) -> BaselineRoute:
    """The old ``find_route``: same checks of the ends and the straight line first."""
    t0 = time.perf_counter()
    motion = MotionSettings() if motion is None else motion
    settings = BaselineSettings() if settings is None else settings
    a, b = robot.check_q(q_from, "q_from"), robot.check_q(q_to, "q_to")
    checker = route_checker(robot, table=table, target=target, motion=motion,
                            resolution=settings.resolution)

    def done(vias, ok, message, nodes=0):
        vias = np.asarray(vias, dtype=float).reshape(-1, robot.nq)
        return BaselineRoute(vias, ok, message, nodes, checker.lines, time.perf_counter() - t0)

    for name, q in (("start", a), ("goal", b)):
        why = checker.why(q)
        if why:
            return done((), False, f"the {name} configuration is in collision: {why}")
    if checker.line(a, b):
        return done((), True, "", 2)
    rng = np.random.default_rng(settings.seed)
    cap = settings.max_nodes
    trees = [_Tree(a, cap), _Tree(b, cap)]
    lo, hi = np.asarray(robot.lower, dtype=float), np.asarray(robot.upper, dtype=float)
    grow = 0
    while trees[0].n + trees[1].n < cap:
        ta, tb = trees[grow], trees[1 - grow]
        q_rand = tb.q[0] if rng.random() < settings.goal_bias else rng.uniform(lo, hi)
        k = ta.nearest(q_rand)
        q_new, _ = _toward(ta.q[k], q_rand, settings.step)
        if checker.line(ta.q[k], q_new):
            k_new = ta.add(q_new, k)
            k_meet = _connect(tb, q_new, checker, settings.step, cap - ta.n)
            if k_meet is not None:
                half_a, half_b = ta.path_to_root(k_new)[::-1], tb.path_to_root(k_meet)[1:]
                path = half_a + half_b if grow == 0 else (half_a + half_b)[::-1]
                path = _shortcut(path, checker)
                return done(path[1:-1], True, "", trees[0].n + trees[1].n)
        grow = 1 - grow
    return done((), False, f"no route found within {cap} nodes", trees[0].n + trees[1].n)
