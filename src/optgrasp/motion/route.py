"""Collision-free joint-space routes past the table, the object and the other obstacles
(OMPL's planners).

A rest-to-rest ruckig segment with phase synchronisation moves along the straight
line in joint space (:func:`~optgrasp.motion.trajectory.plan_motion` uses it), so
a route is a list of via configurations whose straight connecting lines keep the
trajectory check's margins (:class:`~optgrasp.motion.settings.MotionSettings`)
to the table, the object and the other obstacles. Lines are checked on configurations close enough
that no collision shape moves more than ``resolution`` between two of them.
The search is OMPL's (RRT-Connect by default, through its Python bindings) in
the box of the joint limits, with every state and every edge checked by the
clearance checker below; the path is then simplified by OMPL under its own time
budget. Seeded and repeatable: OMPL's random generators are reseeded from
``RouteSettings.seed`` before each search (a search or a simplification that
stops on its time budget rather than on its result can still differ between
runs). Joint values in rad, distances in m, the scene in the robot's base frame.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

try:
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou
except ImportError as exc:  # a core dependency: say how to get it
    raise ImportError("optgrasp.motion.route needs OMPL's Python bindings (ompl 2.x): "
                      "pip install 'ompl>=2.0,<3'") from exc

from optgrasp.collision.checker import ArmChecker
from optgrasp.collision.geometry import Shape, arm_geometry
from optgrasp.collision.selfcollision import self_collision, self_collision_unavailable
from optgrasp.errors import InvalidInput
from optgrasp.motion.settings import MotionSettings
from optgrasp.robot import Robot

#: OMPL planners ``RouteSettings.planner`` may name (sampling planners that stop at their
#: first solution and check edges whole)
PLANNERS = ("RRTConnect", "RRT", "LBKPIECE1")
#: path simplifications: OMPL's vertex reduction repeated while it removes states and the
#: time lasts; OMPL's whole ``simplifySolution`` (its first round runs to the end whatever
#: the time); none
SIMPLIFIERS = ("reduce", "full", "none")


@dataclass(frozen=True)
class RouteSettings:
    """Settings of :func:`find_route`: ``planner`` (one of :data:`PLANNERS`), ``step`` (rad,
    Euclidean in joint space) the planner's range (longest tree edge), ``resolution`` (m)
    the largest motion of a shape between two checked configurations of an edge,
    ``time_budget`` (s) bounds the search and ``max_nodes`` the configurations it adds
    (each accepted edge adds one), ``simplify`` (one of :data:`SIMPLIFIERS`) and
    ``simplify_time`` (s) choose and bound the path simplification, ``seed`` (integer
    >= 0) makes the search repeatable."""

    planner: str = "RRTConnect"
    step: float = 1.0
    resolution: float = 0.005
    time_budget: float = 5.0
    max_nodes: int = 2000
    simplify: str = "reduce"
    simplify_time: float = 0.2
    seed: int = 0

    def __post_init__(self) -> None:
        if self.planner not in PLANNERS:
            raise InvalidInput(f"RouteSettings.planner must be one of {PLANNERS}, "
                               f"got {self.planner!r}")
        if self.simplify not in SIMPLIFIERS:
            raise InvalidInput(f"RouteSettings.simplify must be one of {SIMPLIFIERS}, "
                               f"got {self.simplify!r}")
        for name in ("step", "resolution", "time_budget"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                    math.isfinite(v) and v > 0):
                raise InvalidInput(f"RouteSettings.{name} must be a finite number > 0, got {v!r}")
        st = self.simplify_time
        if isinstance(st, bool) or not isinstance(st, (int, float)) or not (
                math.isfinite(st) and st >= 0):
            raise InvalidInput(f"RouteSettings.simplify_time must be a finite number >= 0 (s), "
                               f"got {st!r}")
        if isinstance(self.max_nodes, bool) or not isinstance(self.max_nodes, int) \
                or self.max_nodes < 2:
            raise InvalidInput(f"RouteSettings.max_nodes must be an integer >= 2, "
                               f"got {self.max_nodes!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or \
                not 0 <= self.seed < 2**31:
            raise InvalidInput(f"RouteSettings.seed must be an integer in [0, 2**31), "
                               f"got {self.seed!r}")


@dataclass(frozen=True, eq=False)
class Route:
    """Result of :func:`find_route`: ``vias`` (k, nq) between the two ends (rad, empty when
    the straight line is free), ``success``, ``message`` (why not), ``planner`` and
    ``time_budget`` (s) it ran with, ``nodes`` the search added, ``lines`` checked,
    ``length`` of the path (rad, Euclidean in joint space, ends included) and the times
    (s): ``time_s`` in all, ``simplify_time_s`` of that in simplification."""

    vias: NDArray[np.float64]
    success: bool
    message: str
    nodes: int
    lines: int
    time_s: float
    planner: str = "RRTConnect"
    time_budget: float = 0.0
    length: float = 0.0
    simplify_time_s: float = 0.0


#: the checker the search functions below use


class _EdgeValidator(ob.MotionValidator):
    """OMPL's motion check of an edge: the checker's straight line at its resolution."""

    def __init__(self, si: Any, checker: ArmChecker, nq: int):
        super().__init__(si)
        self.checker, self.nq, self.accepted = checker, nq, 0

    def checkMotion(self, s1: Any, s2: Any, *last_valid: Any) -> bool:  # OMPL's name
        if last_valid:  # asked only by planners outside PLANNERS (KPIECE, BKPIECE, ...)
            raise NotImplementedError(f"edges are checked whole: the planners of {PLANNERS} "
                                      "do, a planner asking where an edge stops does not")
        ok = self.checker.line(_q(s1, self.nq), _q(s2, self.nq))
        self.accepted += ok
        return ok


def _q(state: Any, nq: int) -> NDArray[np.float64]:
    return np.array([state[i] for i in range(nq)])


def _problem(robot: Robot, a: NDArray[np.float64], b: NDArray[np.float64], checker: ArmChecker,
             settings: RouteSettings) -> tuple[Any, _EdgeValidator]:
    """OMPL's problem: the box of the joint limits, the checker's states and edges, the two
    ends and the planner."""
    nq = robot.nq
    space = ob.RealVectorStateSpace(nq)
    bounds = ob.RealVectorBounds(nq)
    for i in range(nq):
        bounds.setLow(i, float(robot.lower[i]))
        bounds.setHigh(i, float(robot.upper[i]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    si = ss.getSpaceInformation()
    ss.setStateValidityChecker(lambda s: checker.clear(_q(s, nq)[None]))
    edges = _EdgeValidator(si, checker, nq)
    si.setMotionValidator(edges)
    ends = [space.allocState(), space.allocState()]
    for state, q in zip(ends, (a, b), strict=True):
        for i in range(nq):
            state[i] = float(q[i])
    ss.setStartAndGoalStates(ends[0], ends[1])
    planner = getattr(og, settings.planner)(si)
    planner.setRange(settings.step)
    ss.setPlanner(planner)
    return ss, edges


def _simplify(ss: Any, settings: RouteSettings) -> float:
    """Simplify the solution in place; the time it took (s)."""
    t0 = time.perf_counter()
    if settings.simplify == "full":
        ss.simplifySolution(settings.simplify_time)
    elif settings.simplify == "reduce":
        ps, path = ss.getPathSimplifier(), ss.getSolutionPath()
        t_end = t0 + settings.simplify_time
        ps.reduceVertices(path)
        while time.perf_counter() < t_end and ps.reduceVertices(path):
            pass
    return time.perf_counter() - t0


def _search(robot: Robot, a: NDArray[np.float64], b: NDArray[np.float64], checker: ArmChecker,
            settings: RouteSettings) -> tuple[list[NDArray[np.float64]] | None, int, float]:
    """OMPL's search from ``a`` to ``b`` and its simplification: the path (ends included,
    None when none was found), the nodes added and the simplification time (s). Every
    OMPL object lives in this call only and is released before it returns."""
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)  # reseeding after the first search logs an error
    ou.RNG.setSeed(settings.seed + 1)  # every generator made after this is seeded from it
    ou.setLogLevel(ou.LOG_WARN)
    try:
        ss, edges = _problem(robot, a, b, checker, settings)
        ptc = ob.plannerOrTerminationCondition(
            ob.timedPlannerTerminationCondition(settings.time_budget),
            ob.PlannerTerminationCondition(lambda: edges.accepted >= settings.max_nodes))
        if ss.solve(ptc).getStatus() != ob.PlannerStatus.EXACT_SOLUTION:
            return None, edges.accepted, 0.0
        nodes = edges.accepted
        simplify_s = _simplify(ss, settings)
        sol = ss.getSolutionPath()
        path = [_q(sol.getState(i), robot.nq) for i in range(sol.getStateCount())]
        return path, nodes, simplify_s
    finally:
        ou.setLogLevel(level)


def route_checker(robot: Robot, *, table: Any = None, target: Any = None, obstacles: Any = None,
                  held: Shape | None = None, motion: MotionSettings,
                  resolution: float) -> ArmChecker:
    """The checker of a route's states and lines: ``motion``'s margins (m) to ``table``,
    ``target`` and ``obstacles`` (base frame), the robot's own links apart, with ``held``
    (a shape on the arm's last joint: the object carried) kept off the table and the
    obstacles too; lines checked every ``resolution`` (m) of shape motion."""
    return ArmChecker(arm_geometry(robot), table=table, target=target, obstacles=obstacles,
                      held=held,
                      table_margin=motion.table_margin, arm_table_margin=motion.arm_table_margin,
                      object_margin=motion.object_margin, obstacle_margin=motion.obstacle_margin,
                      resolution=resolution,
                      self_collision=None if self_collision_unavailable(robot) else
                      self_collision(robot))


def find_route(robot: Robot, q_from: ArrayLike, q_to: ArrayLike, *, table: Any = None,
               target: Any = None, obstacles: Any = None, held: Shape | None = None,
               motion: MotionSettings | None = None,
               settings: RouteSettings | None = None) -> Route:
    """Via configurations (rad) that take the arm from ``q_from`` to ``q_to`` along straight
    joint-space lines that keep ``motion``'s table and object margins (m) to ``table`` (a
    plane or a box) and ``target`` (the object's box), and its obstacle margin to
    ``obstacles`` (:class:`~optgrasp.collision.obstacles.Obstacles`: the other objects and
    unexplained points), base frame, and the robot's own links apart, searched by OMPL's
    ``settings.planner``. Every arm shape is kept off the object, fingers included; ``held``
    (:func:`~optgrasp.collision.geometry.attached_box`: the object in the hand) is kept off
    the table and the obstacles like the fingers. Bad input raises
    :class:`~optgrasp.errors.InvalidInput`; an end in collision or a search that runs out
    of time or nodes gives ``success`` False with the reason."""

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
    checker = route_checker(robot, table=table, target=target, obstacles=obstacles,
                            held=held, motion=motion, resolution=settings.resolution)

    def done(path, ok, message, nodes=0, simplify_s=0.0):
        path = np.asarray(path, dtype=float).reshape(-1, robot.nq)
        length = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))
        return Route(path[1:-1].copy(), ok, message, nodes, checker.lines,
                     time.perf_counter() - t0, settings.planner, settings.time_budget,
                     length, simplify_s)

    for name, q in (("start", a), ("goal", b)):
        why = checker.why(q)
        if why:
            return done((a, b), False, f"the {name} configuration is in collision: {why}")
    if checker.line(a, b):
        return done((a, b), True, "", 2)
    path, nodes, simplify_s = _search(robot, a, b, checker, settings)
    if path is None:
        return done((a, b), False, f"no route found within {settings.time_budget:g} s and "
                    f"{settings.max_nodes} nodes ({settings.planner})", nodes)
    # tree edges and vertex reduction keep only edges the validator passed; the whole
    # simplification may also repair states, so its path is checked once more
    for qa, qb in zip(path[:-1], path[1:], strict=True) if settings.simplify == "full" else ():
        if not checker.line(qa, qb):
            return done((a, b), False, f"{settings.planner} returned a path through a "
                        f"collision: {checker.why(qb) or 'between two of its states'}", nodes)
    return done(path, True, "", nodes, simplify_s)
