"""``plan_grasp``: the choice of grasp as an optimisation, and the two strategies it replaces.

For every grasp family and discrete symmetry (:mod:`optgrasp.grasp.candidates`)
the planner warm-starts from the closed-form IK of the nominal grasp (any arm:
the NLP IK; :mod:`optgrasp.grasp.warmstart`) and solves one NLP
(:mod:`optgrasp.grasp.nlp`) over the grasp, pre-grasp and lift configurations
and the grasp parameters, keeping the warm start when the NLP does not improve
on it; when no family has a start, a grid of each family's parameters is
searched for one. The objective is

    joint    thesis cost alpha sum w_i |q_i - r_i| of the grasp configuration
    travel   |q - q_current|^2 (when q_current is given)
    approach |q_pre - q|^2 + |q_lift - q|^2
    limits   mean of ((q - mid) / half range)^4 over the three configurations
    centring (s / half depth)^2 + (h / half height)^2 (grasp point off the centre)
    gravity  (approach . up)^2 for a tall object (taken from the side rather than from
             above), else sin^2(alpha), the approach's tilt off its family's direction
    clearance (shortfall of the fingers' free clearance per side below two floors / floor)^2:
             a deeper grasp sits where the fingers narrow; the floor itself (the
             perceived width's uncertainty, or the mechanical minimum) is a bound

each times its weight in :class:`GraspWeights`. The baselines for comparison,
:func:`plan_position_only` (the old Justina strategy) and :func:`plan_thesis`
(Algorithm 4 angles and the geometric IK), return the same :class:`GraspPlan`.
Every pose is a 4x4 tool pose in the robot's base frame (tool z = approach,
y = closing direction); joint values in rad.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from optgrasp.collision.geometry import (
    ARM_TABLE_MARGIN,
    FINGER_TABLE_MARGIN,
    HalfSpace,
    arm_geometry,
    arm_geometry_unavailable,
    table_margins,
    worst_clearance,
)
from optgrasp.collision.obstacles import OBSTACLE_MARGIN, as_obstacles, scene_obstacles
from optgrasp.collision.selfcollision import self_contact
from optgrasp.errors import InvalidInput
from optgrasp.grasp import candidates as cand
from optgrasp.grasp import nlp
from optgrasp.grasp.gripper import JUSTINA_GRIPPER, Gripper
from optgrasp.grasp.neighbours import NeighbourCheck
from optgrasp.grasp.sqp_step import STEPS
from optgrasp.grasp.target import GraspTarget, grasp_target
from optgrasp.grasp.warmstart import Start, WarmStarter, offset_poses
from optgrasp.ik.cost import CostWeights, thesis_cost
from optgrasp.perception.orientation import thesis_grasp_angles
from optgrasp.poses import pose_errors

TERMS = ("joint", "travel", "approach", "limits", "centring", "gravity", "clearance")


@dataclass(frozen=True)
class GraspWeights:
    """Weights of the grasp objective (see the module docstring).

    ``joint`` is the thesis' cost (alpha, per-joint weights, reference
    posture); the others are plain factors (1/rad^2 for travel and approach).
    """

    joint: CostWeights = field(default_factory=CostWeights)
    travel: float = 0.1
    approach: float = 0.3
    limits: float = 0.02
    centring: float = 0.02
    gravity: float = 0.05
    clearance: float = 0.05

    def __post_init__(self) -> None:
        if not isinstance(self.joint, CostWeights):
            raise InvalidInput(f"GraspWeights.joint must be a CostWeights, got {self.joint!r}")
        for name in TERMS[1:]:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v < 0:
                raise InvalidInput(f"GraspWeights.{name} must be a finite number >= 0, got {v!r}")
            object.__setattr__(self, name, float(v))


@dataclass(frozen=True)
class PlannerSettings:
    """Settings of :func:`plan_grasp` (metres and radians).

    ``families`` to try; ``object_margin``: allowance (m) for an uncertain
    object box along the approach, added to the palm's clearance (ASSUMED
    0.01; Kinect boxes of long thin objects on edge can come out 3 cm short,
    but a larger margin loses more grasps than it saves on the benchmark);
    ``max_tilt`` of the approach; ``yaw_tolerance`` about a box's symmetry;
    ``cylinder_sectors``; ``pregrasp_distance`` backed off along the approach,
    lengthened for deep grasps so that the fingertips stay ``pregrasp_clearance``
    short of the object (the trajectory check keeps 10 mm); ``lift_height`` along
    the table normal, or ``min_lift_height`` when no grasp can lift that high (a tall
    object near the top of the workspace); ``max_posture_change``: largest joint
    change (rad) from the grasp to the pre-grasp or lift configuration;
    ``arm_table_margin``: every collision shape of the arm but the fingers (wrist
    servos, forearm) keeps this height (m) above the table at the grasp, pre-grasp
    and lift, the margin the trajectory check applies
    (:class:`~optgrasp.motion.settings.MotionSettings`; the fingers keep its
    ``table_margin``); ``obstacle_margin``: the open fingers, the palm and every arm
    shape keep this clearance (m) to the other objects and unexplained points
    (:mod:`optgrasp.collision.obstacles`) on the joint-space line from the pre-grasp
    to the grasp (the arm also at the lift), checked on configurations where no point
    moves more than ``obstacle_step`` (m), half of which is added to the margin;
    ``starts_per_family``: most variants refined per family, cheapest warm start
    first, stopping at the first feasible one unless ``refine_all`` (then every
    one is refined and becomes an alternative); ``max_iter`` of the SQP;
    ``position_tolerance`` and ``orientation_tolerance`` of the grasp pose (1 mm
    and 0.3 deg, well inside the error of a Kinect-perceived box; the plan's pose
    is where its configuration puts the hand);
    ``offset_position_tolerance`` and ``offset_orientation_tolerance`` of the
    pre-grasp and lift poses, which only route the hand (their plan poses are
    where the configurations put the hand, and are checked there); ``compile``
    the NLP to C; ``qp_solver``: the SQP's inner-QP solver
    (:data:`optgrasp.grasp.sqp_step.STEPS`: "proxqp", or the "active_set" baseline).
    """

    families: tuple[str, ...] = cand.FAMILIES
    object_margin: float = 0.01
    max_tilt: float = math.radians(30.0)
    yaw_tolerance: float = 0.15
    cylinder_sectors: int = 6
    pregrasp_distance: float = 0.08
    pregrasp_clearance: float = 0.02
    lift_height: float = 0.10
    min_lift_height: float = 0.08
    max_posture_change: float = 1.2
    arm_table_margin: float = ARM_TABLE_MARGIN
    obstacle_margin: float = OBSTACLE_MARGIN
    obstacle_step: float = 0.005
    starts_per_family: int = 3
    refine_all: bool = False
    max_iter: int = 30
    position_tolerance: float = 1e-3
    orientation_tolerance: float = 5e-3
    offset_position_tolerance: float = 0.01
    offset_orientation_tolerance: float = math.radians(3.0)
    compile: bool = True
    qp_solver: str = "proxqp"

    def backoff(self, variant: cand.Variant) -> float:
        """Pre-grasp distance (m) of ``variant``: ``pregrasp_distance``, or longer when its
        fingertips would otherwise stop within ``pregrasp_clearance`` of the object."""
        return variant.backoff(self.pregrasp_distance, self.pregrasp_clearance)

    def __post_init__(self) -> None:
        fam = tuple(self.families) if not isinstance(self.families, str) else (self.families,)
        for f in fam:
            if f not in cand.FAMILIES:
                raise InvalidInput(f"unknown grasp family {f!r}; choose from {cand.FAMILIES}")
        if not fam:
            raise InvalidInput("PlannerSettings.families must name at least one family")
        object.__setattr__(self, "families", fam)
        if not (isinstance(self.object_margin, (int, float)) and
                math.isfinite(self.object_margin) and self.object_margin >= 0):
            raise InvalidInput(f"PlannerSettings.object_margin must be a finite length >= 0 m, "
                               f"got {self.object_margin!r}")
        for name in ("pregrasp_distance", "pregrasp_clearance", "lift_height", "min_lift_height",
                     "max_posture_change", "arm_table_margin", "obstacle_step",
                     "position_tolerance", "orientation_tolerance", "offset_position_tolerance",
                     "offset_orientation_tolerance"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InvalidInput(f"PlannerSettings.{name} must be a finite number > 0, "
                                   f"got {v!r}")
        om = self.obstacle_margin
        if isinstance(om, bool) or not isinstance(om, (int, float)) or not math.isfinite(om) \
                or om < 0:
            raise InvalidInput(f"PlannerSettings.obstacle_margin must be a finite length >= 0 m, "
                               f"got {om!r}")
        if self.qp_solver not in STEPS:
            raise InvalidInput(f"PlannerSettings.qp_solver must be one of {sorted(STEPS)}, "
                               f"got {self.qp_solver!r}")
        if self.min_lift_height > self.lift_height:
            raise InvalidInput(f"PlannerSettings.min_lift_height {self.min_lift_height!r} m must "
                               f"not exceed lift_height {self.lift_height!r} m")
        for name, lo in (("starts_per_family", 1), ("max_iter", 1), ("cylinder_sectors", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or v < lo:
                raise InvalidInput(f"PlannerSettings.{name} must be an integer >= {lo}, got {v!r}")
        if not (math.isfinite(self.max_tilt) and 0 <= self.max_tilt < math.pi / 2):
            raise InvalidInput(f"PlannerSettings.max_tilt must be in [0, pi/2) rad, "
                               f"got {self.max_tilt!r}")
        if not (math.isfinite(self.yaw_tolerance) and 0 <= self.yaw_tolerance <= math.pi / 4):
            raise InvalidInput(f"PlannerSettings.yaw_tolerance must be in [0, pi/4] rad, "
                               f"got {self.yaw_tolerance!r}")


@dataclass(frozen=True, eq=False)
class GraspCandidate:
    """One solved variant: poses (base frame), configurations (rad), cost by term.

    ``theta`` = (psi, alpha, s, h) of :mod:`optgrasp.grasp.candidates`.
    """

    family: str
    label: str
    grasp_pose: NDArray[np.float64]
    pregrasp_pose: NDArray[np.float64]
    lift_pose: NDArray[np.float64]
    q: NDArray[np.float64]
    q_pregrasp: NDArray[np.float64]
    q_lift: NDArray[np.float64]
    cost: float
    cost_terms: dict[str, float]
    theta: NDArray[np.float64]
    iterations: int


@dataclass(frozen=True, eq=False)
class GraspPlan:
    """The chosen grasp and what else was considered.

    ``success``; the grasp, pre-grasp and lift poses (4x4, base frame, with
    ``robot.fk(q) == grasp_pose``) and configurations (rad), all None without
    success; ``cost`` (inf without success) and ``cost_terms``; ``family``
    and ``label`` (family@symmetry); ``alternatives``: the other feasible
    grasps, cheapest first; ``reasons``: family -> why it has no grasp;
    ``strategy``; timings (s) and the settings that produced the plan.
    """

    success: bool
    grasp_pose: NDArray[np.float64] | None
    pregrasp_pose: NDArray[np.float64] | None
    lift_pose: NDArray[np.float64] | None
    q: NDArray[np.float64] | None
    q_pregrasp: NDArray[np.float64] | None
    q_lift: NDArray[np.float64] | None
    cost: float
    cost_terms: dict[str, float]
    family: str
    label: str
    alternatives: tuple[GraspCandidate, ...]
    reasons: dict[str, str]
    strategy: str
    time_s: float
    timings: dict[str, float] = field(default_factory=dict)
    settings: dict = field(default_factory=dict, repr=False)

    @property
    def thesis_cost(self) -> float:
        """The thesis' joint-magnitude cost of ``q`` (inf without success)."""
        return self.cost_terms.get("joint", math.inf) if self.success else math.inf


def _failed(strategy: str, reasons: dict[str, str], t0: float, timings=None, settings=None,
            alternatives=()) -> GraspPlan:
    return GraspPlan(False, None, None, None, None, None, None, math.inf, {}, "", "",
                     tuple(alternatives), reasons, strategy, time.perf_counter() - t0,
                     timings or {}, settings or {})


def _from_candidate(c: GraspCandidate, alternatives, reasons, strategy, t0, timings, settings):
    return GraspPlan(True, c.grasp_pose, c.pregrasp_pose, c.lift_pose, c.q, c.q_pregrasp, c.q_lift,
                     c.cost, c.cost_terms, c.family, c.label, tuple(alternatives), reasons,
                     strategy, time.perf_counter() - t0, timings, settings)


def _check_inputs(robot, gripper, weights, settings, q_current):
    if not hasattr(robot, "chain") or not hasattr(robot, "fk"):
        raise InvalidInput(f"robot must be a Robot from load_robot(), got {type(robot).__name__}")
    gripper = JUSTINA_GRIPPER if gripper is None else gripper
    if not isinstance(gripper, Gripper):
        raise InvalidInput(f"gripper must be a Gripper, got {type(gripper).__name__}")
    weights = GraspWeights() if weights is None else weights
    if not isinstance(weights, GraspWeights):
        raise InvalidInput(f"weights must be a GraspWeights, got {type(weights).__name__}")
    settings = PlannerSettings() if settings is None else settings
    if not isinstance(settings, PlannerSettings):
        raise InvalidInput(f"settings must be a PlannerSettings, got {type(settings).__name__}")
    if q_current is not None:
        q_current = robot.check_q(q_current, "q_current")
        if not robot.within_limits(q_current, tol=1e-9):
            raise InvalidInput(f"q_current is outside the joint limits: {q_current.tolist()}")
    return gripper, weights, settings, q_current


def plan_grasp(robot, obj, scene=None, weights: GraspWeights | None = None,
               gripper: Gripper | None = None, q_current=None, *,
               settings: PlannerSettings | None = None, camera_pose=None,
               obstacles=None, camera_position=None) -> GraspPlan:
    """The cheapest feasible grasp of ``obj`` (a ``DetectedObject``) for ``robot``.

    ``scene`` gives the table plane (and the frame: a camera-frame scene needs
    ``camera_pose``, the camera optical frame's 4x4 pose in the base frame);
    ``camera_position`` (base frame, m) of a base-frame scene's camera sets how
    uncertain the object's width is (:func:`~optgrasp.grasp.target.grasp_target`);
    ``q_current`` (rad) the arm's present configuration; ``obstacles``
    (:class:`~optgrasp.collision.obstacles.Obstacles`, base frame) what the hand and the
    arm keep ``settings.obstacle_margin`` from; None takes the scene's other objects
    (:func:`~optgrasp.collision.obstacles.scene_obstacles` without the cloud: no
    unexplained points). Bad input raises :class:`InvalidInput`; an object nothing can
    grasp gives a plan with ``success=False`` and ``reasons`` per family.
    """
    t0 = time.perf_counter()
    if scene is not None and not hasattr(scene, "plane"):
        raise InvalidInput(f"scene must be a Scene (with .plane) or None, got {scene!r}")
    gripper, weights, settings, q_current = _check_inputs(robot, gripper, weights, settings,
                                                          q_current)
    target = grasp_target(obj, scene, camera_pose, camera_position=camera_position)
    if obstacles is None and scene is not None and getattr(scene, "objects", None):
        obstacles = scene_obstacles(scene, None, obj, camera_pose=camera_pose)
    return plan_for_target(robot, target, weights, gripper, q_current, settings, t0,
                           obstacles=obstacles)


def plan_for_target(robot, target: GraspTarget, weights: GraspWeights, gripper: Gripper,
                    q_current, settings: PlannerSettings, t0: float | None = None, *,
                    obstacles=None) -> GraspPlan:
    """:func:`plan_grasp` on an already checked :class:`GraspTarget` (base frame), with
    ``obstacles`` (base frame) or none."""
    t0 = time.perf_counter() if t0 is None else t0
    neighbours = NeighbourCheck(robot, gripper, as_obstacles(obstacles),
                                settings.obstacle_margin, settings.obstacle_step)
    variants, rejected = cand.variants(target, gripper, settings.families, settings.max_tilt,
                                       settings.yaw_tolerance, settings.cylinder_sectors,
                                       settings.object_margin)
    warm = WarmStarter(robot, settings, weights.joint, search="golden")
    return _plan(robot, target, weights, gripper, q_current, settings, t0, variants, rejected,
                 warm, time.perf_counter(), neighbours)


def _plan(robot, target: GraspTarget, weights: GraspWeights, gripper: Gripper, q_current,
          settings: PlannerSettings, t0: float, variants, rejected, warm: WarmStarter,
          t_var: float, neighbours: NeighbourCheck) -> GraspPlan:
    """:func:`plan_for_target` given the object's variants and a warm starter (both kept for
    the retry with a lower lift)."""
    info = {"planner": asdict(settings), "weights": asdict(weights), "gripper": asdict(gripper),
            "arm_table_check": _arm_check_setting(robot),
            "obstacles": list(neighbours.obstacles.names)}
    starts = warm.search(target, variants, settings.families, every=settings.refine_all)
    t_warm = time.perf_counter()
    fn = nlp.residual_function(robot, settings.compile)
    n = robot.nq
    found: list[GraspCandidate] = []
    failures: dict[str, str] = {}

    def refine(family: str, family_starts: list[Start]) -> None:
        for st in family_starts[: settings.starts_per_family]:
            c, why = _refine(robot, fn, target, st, weights, q_current, settings, n, neighbours)
            if c is not None:
                found.append(c)
                if not settings.refine_all:
                    return
            else:
                failures.setdefault(family, why)

    for family in settings.families:
        refine(family, starts[family])
    # nothing from the nominal parameters: search each family's grid for a start
    for family in settings.families:
        if found and not settings.refine_all:
            break
        if any(c.family == family for c in found):
            continue
        more = warm.grid_search(target, variants, family, starts[family])
        more.sort(key=lambda s: (not s.complete, s.cost))
        if more:
            failures.pop(family, None)
            refine(family, more)
    t_nlp = time.perf_counter()
    found.sort(key=lambda c: c.cost)
    reasons = _reasons(settings.families, found, failures, rejected, variants)
    timings = {"variants": t_var - t0, "warm_start": t_warm - t_var, "search": t_nlp - t_warm}
    if not found and variants and settings.min_lift_height < settings.lift_height:
        lower = replace(settings, lift_height=settings.min_lift_height)
        plan = _plan(robot, target, weights, gripper, q_current, lower, t0, variants, rejected,
                     warm.with_settings(lower), time.perf_counter(), neighbours)
        if plan.success:
            return plan
    if not found:
        return _failed("optimised", reasons, t0, timings, info)
    return _from_candidate(found[0], found[1:], reasons, "optimised", t0, timings, info)


def _reasons(families, found, failures, rejected, variants) -> dict[str, str]:
    ok = {c.family for c in found}
    out: dict[str, str] = {}
    for f in families:
        if f in ok:
            continue
        msgs = []
        if f in failures:
            msgs.append(failures[f])
        elif any(v.family == f for v in variants):
            msgs.append("unreachable: no in-limit arm configuration for any grasp tried")
        for r in rejected:
            if r.family == f and r.reason not in msgs:
                msgs.append(r.reason)
        out[f] = "; ".join(msgs) if msgs else "no candidate"
    return out


#: times a grasp whose arm dips to the table is raised by _RAISE_STEP (m) and solved again
_RAISES, _RAISE_STEP = 3, 0.02


def _refine(robot, fn, target, st: Start, weights: GraspWeights, q_current,
            settings: PlannerSettings, n: int, neighbours: NeighbourCheck
            ) -> tuple[GraspCandidate | None, str]:
    """The NLP from the start ``st``; a complete start is kept when the NLP result fails
    or costs more."""
    v = st.variant
    lay = nlp.Layout(n)
    lo_q, hi_q = np.asarray(robot.lower, float), np.asarray(robot.upper, float)
    lower, upper = lay.pack_bounds(lo_q, v.lower), lay.pack_bounds(hi_q, v.upper)
    x0 = lay.pack(st.q, st.q_pre, st.q_lift, st.theta)
    depth = cand.depth_extent(target, v.psi0)
    cost = nlp.CostModel(
        joint_w=weights.joint.joint_weights(n), joint_ref=weights.joint.reference_posture(n),
        q_current=q_current, travel=weights.travel, approach=weights.approach,
        limits=weights.limits, centring=weights.centring, gravity=weights.gravity,
        mid=0.5 * (lo_q + hi_q), half_range=0.5 * (hi_q - lo_q),
        s_norm=max(0.5 * depth, 0.01), h_norm=max(0.5 * float(target.extents[2]), 0.01),
        upright=v.family == "top" and target.tall, clearance=weights.clearance,
        clear_model=v.clearance, clear_floor=v.clearance_floor)
    p = nlp.pack_params(target.frame, v.rotation, v.post, settings.backoff(v),
                        settings.lift_height)
    sol = nlp.solve(fn, p, x0, lower, upper, cost, n, max_iter=settings.max_iter,
                    qp=settings.qp_solver)
    c, why = _candidate(robot, target, v, sol.x, cost, settings, n, sol.iterations, neighbours)
    k = lay.h  # the grasp height h: the NLP does not see the arm's links, so when one
    for _ in range(_RAISES):  # dips to the table, the grasp is raised and solved again
        if c is not None or not why.startswith("collides with the table"):
            break
        lower = lower.copy()
        lower[k] = min(upper[k], sol.x[k] + _RAISE_STEP / nlp.LENGTH_SCALE)
        if lower[k] <= sol.x[k]:
            break
        sol = nlp.solve(fn, p, np.clip(sol.x, lower, upper), lower, upper, cost, n,
                        max_iter=settings.max_iter, qp=settings.qp_solver)
        c, why = _candidate(robot, target, v, sol.x, cost, settings, n, sol.iterations,
                            neighbours)
    # the start's own checks only when it could be kept (its cost is that of a candidate)
    if st.complete and (c is None or sum(cost.terms(x0, n).values()) < c.cost):
        c0, _ = _candidate(robot, target, v, x0, cost, settings, n, 0, neighbours)
        if c0 is not None and (c is None or c0.cost < c.cost):
            return c0, ""
    return c, why


def _candidate(robot, target, v, x, cost: nlp.CostModel, settings, n, iterations,
               neighbours: NeighbourCheck):
    """The grasp at ``x`` if every pose is met within tolerance, the posture holds and the
    hand and the arm keep clear of the table, of ``neighbours``' obstacles and of the
    robot's own body (at the grasp, pre-grasp and lift configurations)."""
    d = nlp.Layout(n).unpack(x)
    q, q_pre, q_lift, theta = d.q, d.q_pre, d.q_lift, d.theta
    G = cand.grasp_pose(target, v.family, theta, v.flipped)
    P, L = offset_poses(target, G, settings.backoff(v), settings.lift_height)
    poses = []
    tight = (settings.position_tolerance, settings.orientation_tolerance)
    loose = (settings.offset_position_tolerance, settings.offset_orientation_tolerance)
    for name, qk, Tk, (p_tol, o_tol) in (("grasp", q, G, tight), ("pre-grasp", q_pre, P, loose),
                                         ("lift", q_lift, L, loose)):
        F = robot.fk(qk)
        pe, oe = pose_errors(F, Tk)
        if pe > p_tol or oe > o_tol:
            return None, (f"unreachable: the {name} pose is missed by {pe * 1e3:.1f} mm / "
                          f"{math.degrees(oe):.1f} deg after {iterations} iterations")
        poses.append(F)
    change = max(float(np.max(np.abs(q_pre - q))), float(np.max(np.abs(q_lift - q))))
    if change > settings.max_posture_change:
        return None, (f"pre-grasp or lift needs a different arm posture: a joint moves "
                      f"{change:.2f} rad > {settings.max_posture_change:.2f} rad")
    why = _arm_below_table(robot, target, (q, q_pre, q_lift), settings.arm_table_margin)
    if why:
        return None, why
    why = neighbours.why(q, q_pre, q_lift)
    if why:
        return None, why
    why = self_contact(robot, (q, q_pre, q_lift))
    if why:
        return None, f"the arm would touch the robot itself: {why}"
    terms = cost.terms(x, n)
    return GraspCandidate(v.family, v.label, poses[0], poses[1], poses[2], q, q_pre, q_lift,
                          float(sum(terms.values())), terms,
                          theta, iterations), ""


def _arm_check_setting(robot) -> str:
    """The arm-table check as recorded in a plan's settings: "on" or why it is skipped."""
    why = arm_geometry_unavailable(robot)
    return "on" if why is None else f"skipped: {why}"


def _arm_below_table(robot, target: GraspTarget, configurations, margin: float) -> str:
    """Why an arm link comes closer than ``margin`` (m; the fingers: the trajectory check's
    ``table_margin``) to the table plane at one of ``configurations`` (grasp, pre-grasp,
    lift), or "" when none does (or when the robot's geometry cannot be checked, see
    :func:`~optgrasp.collision.geometry.arm_geometry_unavailable`)."""
    if arm_geometry_unavailable(robot):
        return ""
    geom = arm_geometry(robot)
    margins = table_margins(geom, FINGER_TABLE_MARGIN, margin)
    slack, d, k, j = worst_clearance(HalfSpace(target.table_normal, target.table_offset),
                                     geom.shapes, geom.poses(np.array(configurations)), margins)
    if slack >= 0.0:
        return ""
    pose = ("grasp", "pre-grasp", "lift")[k]
    return (f"collides with the table: {geom.shapes[j].name} is {d * 1e3:.1f} mm "
            f"from it at the {pose} (margin {margins[j] * 1e3:.1f} mm)")


# -- baselines -------------------------------------------------------------------------------
#: The old strategy's fixed hand: approach straight forward (base +x), fingers closing along
#: base y, tool x pointing down.
FIXED_HAND = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]).T


#: A half turn about the tool's approach axis (z): the same grasp for the two-finger gripper,
#: which the thesis' closed-form IK turns to when the hand as computed is out of its limits.
HALF_TURN = np.diag([-1.0, -1.0, 1.0])


def _hand(closing, approach) -> NDArray[np.float64]:
    y = np.asarray(closing, float) / np.linalg.norm(closing)
    z = np.asarray(approach, float) / np.linalg.norm(approach)
    return np.column_stack([np.cross(y, z), y, z])


def thesis_hand(obj_axes, normal=(0.0, 0.0, 1.0)) -> tuple[NDArray[np.float64], str]:
    """The thesis' Algorithm 4 as a hand rotation (base frame) and its family.

    The angle atan(minor.y / minor.x) of :func:`~optgrasp.perception.orientation.
    thesis_grasp_angles` is read as the direction of the fingers' closing axis in the
    table plane. A tall object (major axis along z) is taken from the side with a
    horizontal approach perpendicular to it, pointing away from the robot (+x); a lying
    one from above. No tilt and no other choice; :func:`plan_thesis` turns to the hand
    turned by :data:`HALF_TURN` when this one is out of reach, as the thesis' IK does.
    """

    ang = thesis_grasp_angles(np.asarray(obj_axes, dtype=float))
    up = np.asarray(normal, float)
    if ang.tall:
        c = np.array([math.cos(ang.yaw), math.sin(ang.yaw), 0.0])
        a = np.cross(up, c)
        if a[0] < 0:
            a = -a
        return _hand(c, a), "side"
    c = np.array([math.cos(ang.roll), math.sin(ang.roll), 0.0])
    return _hand(c, -up), "top"


def _fixed_plan(robot, target: GraspTarget, R, family, strategy, gripper, settings, t0,
                weights: CostWeights):
    G = np.eye(4)
    G[:3, :3] = R
    G[:3, 3] = target.centroid
    P, L = offset_poses(target, G, settings.pregrasp_distance, settings.lift_height)
    warm = WarmStarter(robot, settings, weights)
    res = warm.ik(G)
    info = {"planner": asdict(settings), "gripper": asdict(gripper)}
    if not res.success:
        return _failed(strategy, {family: f"unreachable: IK {res.status.value}"}, t0, {}, info)
    out = [res.q]
    for name, T in (("pre-grasp", P), ("lift", L)):
        r2 = warm.ik(T, res.q)
        if not r2.success:
            return _failed(strategy, {family: f"unreachable: {name} IK {r2.status.value}"},
                           t0, {}, info)
        out.append(r2.q)
    q, qp, ql = out
    cost = float(thesis_cost(q, weights))
    c = GraspCandidate(family, family, robot.fk(q), robot.fk(qp), robot.fk(ql), q, qp, ql, cost,
                       {"joint": cost}, np.full(4, np.nan), 0)
    return _from_candidate(c, (), {}, strategy, t0, {}, info)


def plan_position_only(robot, obj, scene=None, gripper: Gripper | None = None, *,
                       settings: PlannerSettings | None = None, camera_pose=None,
                       weights: CostWeights | None = None, q_current=None) -> GraspPlan:
    """The old Justina strategy: the object's centroid with a fixed hand orientation
    (:data:`FIXED_HAND`: approach along base +x) and the closed-form IK (any arm: NLP).
    ``q_current`` is accepted, as :func:`plan_grasp` takes it, and not used."""
    t0 = time.perf_counter()
    gripper, _, settings, _ = _check_inputs(robot, gripper, None, settings, None)
    target = grasp_target(obj, scene, camera_pose)
    return _fixed_plan(robot, target, FIXED_HAND, "side", "position_only", gripper, settings,
                       t0, weights or CostWeights())


def plan_thesis(robot, obj, scene=None, gripper: Gripper | None = None, *,
                settings: PlannerSettings | None = None, camera_pose=None,
                weights: CostWeights | None = None, q_current=None) -> GraspPlan:
    """The thesis' strategy: Algorithm 4 angles of the object's PCA axes
    (:func:`thesis_hand`) with the tool point (0.165 m beyond the wrist centre) at the
    object's centroid, and the closed-form IK (any arm: NLP). When the grasp, pre-grasp or
    lift of that hand is out of reach, its half turn about the approach
    (:data:`HALF_TURN`) is tried (the thesis' IK turns the wrist by pi to stay within the
    limits). ``q_current`` is accepted, as :func:`plan_grasp` takes it, and not used."""
    t0 = time.perf_counter()
    gripper, _, settings, _ = _check_inputs(robot, gripper, None, settings, None)
    target = grasp_target(obj, scene, camera_pose)
    axes = np.asarray(getattr(obj, "axes", None), dtype=float)
    if axes.shape != (3, 3) or not np.all(np.isfinite(axes)):
        raise InvalidInput(f"object has no finite (3, 3) PCA axes: {getattr(obj, 'axes', None)!r}")
    if camera_pose is not None:
        axes = axes @ np.asarray(camera_pose, float)[:3, :3].T
    R, family = thesis_hand(axes, target.table_normal)
    plan = _fixed_plan(robot, target, R, family, "thesis", gripper, settings, t0,
                       weights or CostWeights())
    if plan.success:
        return plan
    turned = _fixed_plan(robot, target, R @ HALF_TURN, family, "thesis", gripper, settings, t0,
                         weights or CostWeights())
    return turned if turned.success else replace(plan, time_s=time.perf_counter() - t0)
