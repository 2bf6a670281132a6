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

each times its weight in :class:`~optgrasp.grasp.settings.GraspWeights`. The baselines
for comparison are in :mod:`optgrasp.grasp.baselines`; all return a
:class:`~optgrasp.grasp.results.GraspPlan`.
Every pose is a 4x4 tool pose in the robot's base frame (tool z = approach,
y = closing direction); joint values in rad.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import asdict, replace

import numpy as np

from optgrasp.collision.geometry import arm_geometry_unavailable
from optgrasp.collision.obstacles import as_obstacles, scene_obstacles
from optgrasp.errors import InvalidInput
from optgrasp.grasp import candidates as cand
from optgrasp.grasp import nlp, objective
from optgrasp.grasp.gripper import Gripper
from optgrasp.grasp.layout import LENGTH_SCALE, Layout
from optgrasp.grasp.limits import GraspLimits, SelfLimit, TableLimit
from optgrasp.grasp.neighbours import NeighbourCheck
from optgrasp.grasp.results import GraspCandidate, GraspPlan, failed_plan, plan_of
from optgrasp.grasp.settings import GraspWeights, PlannerSettings, check_inputs
from optgrasp.grasp.target import GraspTarget, grasp_target
from optgrasp.grasp.warmstart import Start, WarmStarter, offset_poses
from optgrasp.poses import pose_errors_batch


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
    grasp gives a plan with ``success=False`` and ``reasons`` per family. The plan's
    ``timings`` (s): ``variants``, ``warm_start`` and ``search``, and ``full_lift`` (the
    attempt at ``settings.lift_height``) when it lifts only ``min_lift_height``.
    """
    t0 = time.perf_counter()
    if scene is not None and not hasattr(scene, "plane"):
        raise InvalidInput(f"scene must be a Scene (with .plane) or None, got {scene!r}")
    gripper, weights, settings, q_current = check_inputs(robot, gripper, weights, settings,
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
    limits = GraspLimits(TableLimit(robot, target, settings.arm_table_margin), neighbours,
                         (SelfLimit(robot),))
    variants, rejected = cand.variants(target, gripper, settings.families, settings.max_tilt,
                                       settings.yaw_tolerance, settings.cylinder_sectors,
                                       settings.object_margin)
    warm = WarmStarter(robot, settings, weights.joint, search="golden")
    return _plan(robot, target, weights, gripper, q_current, settings, t0, variants, rejected,
                 warm, time.perf_counter(), limits)


def _plan(robot, target: GraspTarget, weights: GraspWeights, gripper: Gripper, q_current,
          settings: PlannerSettings, t0: float, variants, rejected, warm: WarmStarter,
          t_var: float, limits: GraspLimits) -> GraspPlan:
    """:func:`plan_for_target` given the object's variants and a warm starter (both kept for
    the retry with a lower lift)."""
    info = {"planner": _as_dict(settings), "weights": _as_dict(weights),
            "gripper": _as_dict(gripper), "arm_table_check": _arm_check_setting(robot),
            "obstacles": list(limits.neighbours.obstacles.names)}
    starts = warm.search(target, variants, settings.families, every=settings.refine_all)
    t_warm = time.perf_counter()
    fn = nlp.residual_function(robot, settings.compile)
    n = robot.nq
    found: list[GraspCandidate] = []
    failures: dict[str, str] = {}

    def refine(family: str, family_starts: list[Start]) -> None:
        for st in family_starts[: settings.starts_per_family]:
            c, why = _refine(robot, fn, target, st, weights, q_current, settings, n, limits)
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
        t_retry = time.perf_counter()
        plan = _plan(robot, target, weights, gripper, q_current, lower, t0, variants, rejected,
                     warm.with_settings(lower), t_retry, limits)
        if plan.success:
            # the retry's own timings, with the variants and the attempt at the full lift
            plan.timings.update(variants=t_var - t0, full_lift=t_retry - t_var)
            return plan
    if not found:
        return failed_plan("optimised", reasons, t0, timings, info)
    return plan_of(found[0], found[1:], reasons, "optimised", t0, timings, info)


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
            settings: PlannerSettings, n: int, limits: GraspLimits
            ) -> tuple[GraspCandidate | None, str]:
    """The NLP from the start ``st``; a complete start is kept when the NLP result fails
    or costs more."""
    v = st.variant
    lay = Layout(n)
    lo_q, hi_q = np.asarray(robot.lower, float), np.asarray(robot.upper, float)
    lower, upper = lay.pack_bounds(lo_q, v.lower), lay.pack_bounds(hi_q, v.upper)
    x0 = lay.pack(st.q, st.q_pre, st.q_lift, st.theta)
    depth = cand.depth_extent(target, v.psi0)
    cost = objective.CostModel(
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
    c, why = _candidate(robot, target, v, sol.x, cost, settings, n, sol.iterations, limits)
    k = lay.h  # the grasp height h: the NLP does not see the arm's links, so when one
    for _ in range(_RAISES):  # dips to the table, the grasp is raised and solved again
        if c is not None or not why.startswith("collides with the table"):
            break
        lower = lower.copy()
        lower[k] = min(upper[k], sol.x[k] + _RAISE_STEP / LENGTH_SCALE)
        if lower[k] <= sol.x[k]:
            break
        sol = nlp.solve(fn, p, np.clip(sol.x, lower, upper), lower, upper, cost, n,
                        max_iter=settings.max_iter, qp=settings.qp_solver)
        c, why = _candidate(robot, target, v, sol.x, cost, settings, n, sol.iterations,
                            limits)
    # the start's own checks only when it could be kept (its cost is that of a candidate)
    if st.complete and (c is None or sum(cost.terms(x0, n).values()) < c.cost):
        c0, _ = _candidate(robot, target, v, x0, cost, settings, n, 0, limits)
        if c0 is not None and (c is None or c0.cost < c.cost):
            return c0, ""
    return c, why


def _candidate(robot, target, v, x, cost: objective.CostModel, settings, n, iterations,
               limits: GraspLimits):
    """The grasp at ``x`` if every pose is met within tolerance, the posture holds and
    every one of ``limits`` holds (the table, the other objects, the robot's own body)."""
    d = Layout(n).unpack(x)
    q, q_pre, q_lift, theta = d.q, d.q_pre, d.q_lift, d.theta
    G = cand.grasp_pose(target, v.family, theta, v.flipped)
    P, L = offset_poses(target, G, settings.backoff(v), settings.lift_height)
    ev = limits.evaluate(q, q_pre, q_lift)      # posed once: the poses, the limits
    poses = ev.tool
    pe, oe = pose_errors_batch(poses, np.array((G, P, L)))
    tight = (settings.position_tolerance, settings.orientation_tolerance)
    loose = (settings.offset_position_tolerance, settings.offset_orientation_tolerance)
    for k, (name, (p_tol, o_tol)) in enumerate((("grasp", tight), ("pre-grasp", loose),
                                                ("lift", loose))):
        if pe[k] > p_tol or oe[k] > o_tol:
            return None, (f"unreachable: the {name} pose is missed by {pe[k] * 1e3:.1f} mm / "
                          f"{math.degrees(oe[k]):.1f} deg after {iterations} iterations")
    change = max(float(np.abs(q_pre - q).max()), float(np.abs(q_lift - q).max()))
    if change > settings.max_posture_change:
        return None, (f"pre-grasp or lift needs a different arm posture: a joint moves "
                      f"{change:.2f} rad > {settings.max_posture_change:.2f} rad")
    why = limits.why(q, q_pre, q_lift, ev)
    if why:
        return None, why
    terms = cost.terms(x, n)
    return GraspCandidate(v.family, v.label, poses[0], poses[1], poses[2], q, q_pre, q_lift,
                          float(sum(terms.values())), terms,
                          theta, iterations), ""


@functools.lru_cache(maxsize=32)
def _settings_dict(value) -> dict:
    return asdict(value)


def _copy_dicts(d: dict) -> dict:
    return {k: _copy_dicts(v) if isinstance(v, dict) else v for k, v in d.items()}


def _as_dict(value) -> dict:
    """``dataclasses.asdict`` of a frozen settings object (computed once per value; each
    plan gets its own copy; an unhashable one every time)."""
    try:
        return _copy_dicts(_settings_dict(value))
    except TypeError:
        return asdict(value)


def _arm_check_setting(robot) -> str:
    """The arm-table check as recorded in a plan's settings: "on" or why it is skipped."""
    why = arm_geometry_unavailable(robot)
    return "on" if why is None else f"skipped: {why}"
