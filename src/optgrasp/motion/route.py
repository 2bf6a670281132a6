"""Collision-free joint-space routes past the table, the object and the other obstacles
(RRT-Connect, then shortcuts).

A rest-to-rest ruckig segment with phase synchronisation moves along the straight
line in joint space (:func:`~optgrasp.motion.trajectory.plan_motion` uses it), so
a route is a list of via configurations whose straight connecting lines keep the
trajectory check's margins (:class:`~optgrasp.motion.settings.MotionSettings`)
to the table and the object. Lines are checked on configurations close enough
that no collision shape moves more than ``resolution`` between two of them.
Joint values in rad, distances in m, the scene in the robot's base frame.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgrasp.collision.checker import ArmChecker
from optgrasp.collision.geometry import arm_geometry
from optgrasp.errors import InvalidInput
from optgrasp.motion.settings import MotionSettings
from optgrasp.robot import Robot


@dataclass(frozen=True)
class RouteSettings:
    """Settings of :func:`find_route`: ``step`` (rad, Euclidean in joint space) is the
    longest tree edge, ``resolution`` (m) the largest motion of a shape between two
    checked configurations, ``max_nodes`` bounds both trees together, ``goal_bias``
    is the chance of growing toward the other tree's root, ``seed`` makes the search
    repeatable."""

    step: float = 0.5
    resolution: float = 0.005
    max_nodes: int = 2000
    goal_bias: float = 0.1
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("step", "resolution"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                    math.isfinite(v) and v > 0):
                raise InvalidInput(f"RouteSettings.{name} must be a finite number > 0, got {v!r}")
        if isinstance(self.max_nodes, bool) or not isinstance(self.max_nodes, int) \
                or self.max_nodes < 2:
            raise InvalidInput(f"RouteSettings.max_nodes must be an integer >= 2, "
                               f"got {self.max_nodes!r}")
        gb = self.goal_bias
        if isinstance(gb, bool) or not isinstance(gb, (int, float)) or not 0.0 <= gb <= 1.0:
            raise InvalidInput(f"RouteSettings.goal_bias must be in [0, 1], got {gb!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise InvalidInput(f"RouteSettings.seed must be an integer, got {self.seed!r}")


@dataclass(frozen=True, eq=False)
class Route:
    """Result of :func:`find_route`: ``vias`` (k, nq) between the two ends (rad, empty when
    the straight line is free), ``success``, ``message`` (why not), ``nodes`` grown,
    ``lines`` checked and the search time (s)."""

    vias: NDArray[np.float64]
    success: bool
    message: str
    nodes: int
    lines: int
    time_s: float


#: the checker the search functions below use
_Checker = ArmChecker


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


def _toward(q_from: NDArray[np.float64], q_to: NDArray[np.float64], step: float):
    d = q_to - q_from
    dist = float(np.linalg.norm(d))
    return (q_to, True) if dist <= step else (q_from + d * (step / dist), False)


def _connect(tree: _Tree, q: NDArray[np.float64], checker: _Checker, step: float,
             capacity: int) -> int | None:
    """Grow ``tree`` toward ``q`` step by step; the index of ``q`` once reached, else None."""
    k = tree.nearest(q)
    while tree.n < capacity:
        q_next, reached = _toward(tree.q[k], q, step)
        if not checker.line(tree.q[k], q_next):
            return None
        k = tree.add(q_next, k)
        if reached:
            return k
    return None


def _shortcut(path: list[NDArray[np.float64]], checker: _Checker) -> list[NDArray[np.float64]]:
    """From each kept configuration, jump to the farthest one it sees in a straight line."""
    out, i = [path[0]], 0
    while i < len(path) - 1:
        j = len(path) - 1
        while j > i + 1 and not checker.line(path[i], path[j]):
            j -= 1
        out.append(path[j])
        i = j
    return out


def find_route(robot: Robot, q_from: ArrayLike, q_to: ArrayLike, *, table: Any = None,
               target: Any = None, obstacles: Any = None, motion: MotionSettings | None = None,
               settings: RouteSettings | None = None) -> Route:
    """Via configurations (rad) that take the arm from ``q_from`` to ``q_to`` along straight
    joint-space lines that keep ``motion``'s table and object margins (m) to ``table`` (a
    plane or a box) and ``target`` (the object's box), and its obstacle margin to
    ``obstacles`` (:class:`~optgrasp.collision.obstacles.Obstacles`: the other objects and
    unexplained points), base frame. Every arm shape is kept off the object, fingers
    included. Bad input raises
    :class:`~optgrasp.errors.InvalidInput`; an end in collision or a search that runs out
    of nodes gives ``success`` False with the reason."""

    t0 = time.perf_counter()
    motion = MotionSettings() if motion is None else motion
    settings = RouteSettings() if settings is None else settings
    if not isinstance(motion, MotionSettings):
        raise InvalidInput(f"motion must be a MotionSettings, got {type(motion).__name__}")
    if not isinstance(settings, RouteSettings):
        raise InvalidInput(f"settings must be a RouteSettings, got {type(settings).__name__}")
    ends = []
    for name, q in (("q_from", q_from), ("q_to", q_to)):
        q = robot.check_q(q, name)
        if not robot.within_limits(q):
            raise InvalidInput(f"{name} is outside the joint limits: {np.round(q, 4).tolist()}")
        ends.append(q)
    a, b = ends
    checker = ArmChecker(arm_geometry(robot), table=table, target=target, obstacles=obstacles,
                         table_margin=motion.table_margin,
                         arm_table_margin=motion.arm_table_margin,
                         object_margin=motion.object_margin,
                         obstacle_margin=motion.obstacle_margin, resolution=settings.resolution)

    def done(vias, ok, message, nodes=0):
        vias = np.asarray(vias, dtype=float).reshape(-1, robot.nq)
        return Route(vias, ok, message, nodes, checker.lines, time.perf_counter() - t0)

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
