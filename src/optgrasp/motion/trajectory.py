"""Pick trajectories: chained time-optimal, jerk-limited state-to-state ruckig segments.

``plan_motion(robot, q_start, plan)`` turns a grasp plan (anything with
``q_pregrasp``, ``q``, ``q_lift`` and optionally ``q_retreat``, joint values in
rad) into the segments approach -> grasp -> close -> lift -> retreat;
``plan_motion(robot, q_start, [q1, q2, ...])`` moves through configurations.
Every segment runs from rest to rest (the first from ``qd_start``) with one
offline ``Ruckig(dofs)`` calculation; no waypoints are ever given to ruckig.
Phase synchronisation makes a segment from rest follow the straight line in
joint space, the path that :mod:`optgrasp.motion.route` checks.
Each segment is checked against the joint limits (ruckig's position extrema)
and, sampled, against the table, the object and the other obstacles
(``optgrasp.collision``). Scene inputs are in the robot's base frame. The same
samples are checked against the robot's own links (torso, head, other arm) with or
without a scene.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from ruckig import InputParameter, Result, Ruckig, RuckigError, Synchronization
from ruckig import Trajectory as RuckigTrajectory

from optgrasp.collision import geometry as col
from optgrasp.collision.geometry import arm_geometry, table_margins
from optgrasp.collision.obstacles import Obstacles, as_obstacles
from optgrasp.collision.selfcollision import (
    SELF_MARGIN,
    self_collision,
    self_collision_unavailable,
)
from optgrasp.errors import InvalidInput
from optgrasp.motion.segments import OK, Clearance, GripperCommand, Segment, Trajectory
from optgrasp.motion.segments import SegmentStatus as S
from optgrasp.motion.settings import MotionSettings
from optgrasp.robot import Robot

#: Slack (rad) on the joint limits for ruckig's position extrema (rounding); the
#: configurations themselves must lie within the limits exactly.
LIMIT_TOL = 1e-9
#: Clearances to the obstacles are refined up to this distance (m); farther, a segment's record
#: holds a lower bound (above it).
OBSTACLE_RECORD_HORIZON = 0.03
#: Which shapes are checked against the object box during a segment.
OBJECT_ALL, OBJECT_ARM, OBJECT_NONE = "all", "arm", "none"


@dataclass(frozen=True, eq=False)
class Waypoint:
    """A configuration to move to (rad), for :func:`plan_motion` with a sequence.

    ``near`` marks a segment next to the object: slower limits, and the
    fingers may enter the object's box; ``carry`` one with the object in the hand (its box
    attached to the hand; against the obstacles grown by ``carry_pad`` unless ``near``).
    ``hold`` > 0 keeps the arm at ``q`` for that many seconds instead (``q`` must then equal
    the previous one);
    ``gripper`` is issued at the segment's start.
    """

    q: ArrayLike
    name: str = ""
    near: bool = False
    hold: float = 0.0
    gripper: GripperCommand | None = None
    object_shapes: str = OBJECT_ALL
    carry: bool = False


def plan_motion(robot: Robot, q_start: ArrayLike, plan: Any, *,
                qd_start: ArrayLike | None = None, table: Any = None, target: Any = None,
                obstacles: Any = None, q_retreat: ArrayLike | None = None, via: Sequence[Any] = (),
                settings: MotionSettings | None = None) -> Trajectory:
    """Plan the motion from ``q_start`` (rad, at rest unless ``qd_start`` rad/s) through
    a grasp ``plan`` or a sequence of configurations / :class:`Waypoint`.

    ``table``: a plane (``.normal``/``.offset`` or a tuple, normal up) or a box
    (``.frame``/``.extents``); ``target``: the object's box (``.frame``/``.extents``
    or a tuple); ``obstacles``: the other objects and unexplained points
    (:class:`~optgrasp.collision.obstacles.Obstacles`), which every shape, fingers and a
    carried object included, keeps ``settings.obstacle_margin`` off on every segment
    (status "obstacle_collision" naming the obstacle); all in the base frame, all
    optional (no check without them).
    ``q_retreat`` overrides the plan's retreat configuration (default: its
    ``q_retreat``, else its pre-grasp). ``via`` (configurations or
    :class:`Waypoint`) are passed through, at rest, before the plan's first
    configuration, e.g. a ready posture that lifts the hand over the table's
    edge. Bad input raises :class:`InvalidInput`;
    limit violations and collisions are reported in the result's ``status``.
    """
    settings = MotionSettings() if settings is None else settings
    if not isinstance(settings, MotionSettings):
        raise InvalidInput(f"settings must be a MotionSettings, got {type(settings).__name__}")
    q0 = _check_config(robot, q_start, "q_start")
    qd0 = np.zeros(robot.nq) if qd_start is None else robot.check_q(qd_start, "qd_start")
    steps = _waypoints(robot, via, "via", "via") + _steps_from_plan(robot, plan, q_retreat,
                                                                    settings)
    scene_table = None if table is None else col.as_obstacle(table)
    scene_target = None if target is None else col.as_box(target, "target")
    scene_obstacles = as_obstacles(obstacles)

    t0 = time.perf_counter()
    segments, failure = _plan_segments(robot, q0, qd0, steps, settings)
    plan_time = time.perf_counter() - t0

    check_time = 0.0
    if scene_table is not None or scene_target is not None or len(scene_obstacles) or \
            self_collision_unavailable(robot) is None:
        t0 = time.perf_counter()
        segments = _check_collisions(robot, segments, steps, scene_table, scene_target,
                                     scene_obstacles, settings)
        check_time = time.perf_counter() - t0

    status, message = OK, ""
    for seg in segments:
        if seg.status != OK:
            status, message = seg.status, seg.message
            break
    if failure is not None:
        status, message = failure if status == OK else (status, message)
    return Trajectory(tuple(segments), robot.joint_names, status, message, settings,
                      plan_time, check_time)


def _check_config(robot: Robot, q: ArrayLike, name: str) -> NDArray[np.float64]:
    q = robot.check_q(q, name)
    for j, (v, lo, hi) in enumerate(zip(q, robot.lower, robot.upper, strict=True)):
        if not lo <= v <= hi:
            raise InvalidInput(f"{name}: joint {robot.joint_names[j]} = {v:.6g} rad is outside "
                               f"its limits [{lo:.6g}, {hi:.6g}]")
    return q


def _steps_from_plan(robot: Robot, plan: Any, q_retreat: ArrayLike | None,
                     settings: MotionSettings) -> list[Waypoint]:
    if hasattr(plan, "q_pregrasp"):
        if getattr(plan, "success", True) is False:
            raise InvalidInput("plan.success is False: there is no grasp to move to "
                               f"(status {getattr(plan, 'status', 'unknown')!r})")
        for attr in ("q", "q_lift"):
            if getattr(plan, attr, None) is None:
                raise InvalidInput(f"plan has no {attr}: a grasp plan needs q_pregrasp, q and "
                                   "q_lift")
        q_pre = _check_config(robot, plan.q_pregrasp, "plan.q_pregrasp")
        q_grasp = _check_config(robot, plan.q, "plan.q")
        q_lift = _check_config(robot, plan.q_lift, "plan.q_lift")
        if q_retreat is not None:
            q_ret = _check_config(robot, q_retreat, "q_retreat")
        elif getattr(plan, "q_retreat", None) is not None:
            q_ret = _check_config(robot, plan.q_retreat, "plan.q_retreat")
        else:
            q_ret = q_pre
        return [
            Waypoint(q_pre, "approach", gripper=GripperCommand("open", settings.open_width)),
            Waypoint(q_grasp, "grasp", near=True, object_shapes=OBJECT_ARM),
            Waypoint(q_grasp, "close", hold=settings.gripper_time, object_shapes=OBJECT_ARM,
                     gripper=GripperCommand("close", settings.close_width)),
            Waypoint(q_lift, "lift", near=True, object_shapes=OBJECT_NONE),
            Waypoint(q_ret, "retreat", near=True, object_shapes=OBJECT_NONE, carry=True),
        ]
    if q_retreat is not None:
        raise InvalidInput("q_retreat applies to a grasp plan, not to a sequence of "
                           "configurations")
    if isinstance(plan, (str, bytes)) or not isinstance(plan, (Sequence, np.ndarray)):
        raise InvalidInput("plan must be a grasp plan (with q_pregrasp, q, q_lift) or a "
                           f"sequence of configurations, got {type(plan).__name__}")
    if len(plan) == 0:
        raise InvalidInput("plan is an empty sequence of configurations")
    return _waypoints(robot, plan, "plan", "move")


def _waypoints(robot: Robot, items: Any, label: str, prefix: str) -> list[Waypoint]:
    """Checked waypoints from configurations or :class:`Waypoint` (``label[i]`` in errors;
    unnamed ones become ``prefix1``, ``prefix2``, ...)."""
    if isinstance(items, np.ndarray) and items.ndim == 2:
        items = list(items)
    if isinstance(items, (str, bytes)) or not isinstance(items, (Sequence, np.ndarray)):
        raise InvalidInput(f"{label} must be a sequence of configurations, got "
                           f"{type(items).__name__}")
    steps = []
    for i, item in enumerate(items):
        wp = item if isinstance(item, Waypoint) else Waypoint(item)
        q = _check_config(robot, wp.q, f"{label}[{i}]")
        if wp.object_shapes not in (OBJECT_ALL, OBJECT_ARM, OBJECT_NONE):
            raise InvalidInput(f"{label}[{i}].object_shapes must be 'all', 'arm' or 'none', "
                               f"got {wp.object_shapes!r}")
        if not (np.isfinite(wp.hold) and wp.hold >= 0):
            raise InvalidInput(f"{label}[{i}].hold must be a duration >= 0 (s), got {wp.hold!r}")
        steps.append(Waypoint(q, wp.name or f"{prefix}{i + 1}", wp.near, float(wp.hold),
                              wp.gripper, wp.object_shapes, wp.carry))
    return steps


def _plan_segments(robot: Robot, q0: NDArray[np.float64], qd0: NDArray[np.float64],
                   steps: list[Waypoint], settings: MotionSettings
                   ) -> tuple[list[Segment], tuple[str, str] | None]:
    n = robot.nq
    otg, inp = Ruckig(n), InputParameter(n)
    zeros = [0.0] * n
    inp.current_acceleration = zeros
    inp.target_velocity = zeros
    inp.target_acceleration = zeros
    inp.synchronization = Synchronization.Phase  # rest to rest: a straight joint-space line
    segments: list[Segment] = []
    q_prev, qd_prev, t = q0, qd0, 0.0
    for step in steps:
        if step.hold > 0:
            if np.any(np.abs(step.q - q_prev) > LIMIT_TOL) or np.any(qd_prev != 0):
                raise InvalidInput(f"hold segment {step.name!r} must start at rest at its own "
                                   f"configuration {np.asarray(step.q).tolist()}")
            z = np.zeros(n)
            segments.append(Segment(step.name, t, step.hold, q_prev, q_prev, z, z, z,
                                    step.near, step.gripper, Clearance()))
            t += step.hold
            continue
        v, a, j = settings.limits.resolve(robot.velocity_limit, near=step.near)
        inp.current_position = q_prev.tolist()
        inp.current_velocity = qd_prev.tolist()
        inp.target_position = np.asarray(step.q).tolist()
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = v.tolist(), a.tolist(), j.tolist()
        traj = RuckigTrajectory(n)
        try:
            result = otg.calculate(inp, traj)
        except RuckigError as exc:
            lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
            first = lines[0].removesuffix("input:").strip() if lines else type(exc).__name__
            return segments, (S.RUCKIG_ERROR, f"segment {step.name!r}: ruckig found no "
                                              f"trajectory ({first})")
        if result not in (Result.Working, Result.Finished):
            return segments, (S.RUCKIG_ERROR, f"segment {step.name!r}: ruckig returned {result}")
        status, message = _check_extrema(robot, traj, step.name)
        segments.append(Segment(step.name, t, traj.duration, q_prev, np.asarray(step.q),
                                v, a, j, step.near, step.gripper, Clearance(), status,
                                message, traj))
        t += traj.duration
        q_prev, qd_prev = np.asarray(step.q), np.zeros(n)
    return segments, None


def _check_extrema(robot: Robot, traj: RuckigTrajectory, name: str) -> tuple[str, str]:
    for k, ext in enumerate(traj.position_extrema):
        lo, hi = robot.lower[k], robot.upper[k]
        if ext.min < lo - LIMIT_TOL:
            return S.JOINT_LIMITS, (f"segment {name!r}: joint {robot.joint_names[k]} reaches "
                                    f"{ext.min:.6g} rad at t = {ext.t_min:.3f} s, below its "
                                    f"lower limit {lo:.6g}")
        if ext.max > hi + LIMIT_TOL:
            return S.JOINT_LIMITS, (f"segment {name!r}: joint {robot.joint_names[k]} reaches "
                                    f"{ext.max:.6g} rad at t = {ext.t_max:.3f} s, above its "
                                    f"upper limit {hi:.6g}")
    return OK, ""


def _check_collisions(robot: Robot, segments: list[Segment], steps: list[Waypoint],
                      table: col.Obstacle | None, target: col.BoxObstacle | None,
                      obstacles: Obstacles, settings: MotionSettings) -> list[Segment]:
    geom = arm_geometry(robot)
    shapes = geom.shapes
    carried: tuple[col.Shape, col.Shape] | None = None  # as held; grown by carry_pad
    q_closed: NDArray[np.float64] | None = None  # where the gripper closed on the object
    out = []
    # segments stop at the first step ruckig could not plan
    for seg, step in zip(segments, steps, strict=False):
        if seg.gripper is not None and seg.gripper.action == "close":
            q_closed = seg.q_to
        t, Q = _samples(seg, settings)
        poses = geom.poses(Q)
        seg_shapes = padded = shapes
        grown = False
        if step.carry and carried is None and target is not None:
            q_held = seg.q_from if q_closed is None else q_closed
            carried = (col.attached_box(geom, target, q_held),
                       col.attached_box(geom, col.grown(target, settings.carry_pad), q_held))
        if step.carry and carried is not None:
            extra = geom.joint_frames(Q)[:, carried[0].joint] @ carried[0].placement
            poses = np.concatenate([poses, extra[:, None]], axis=1)
            seg_shapes = shapes + (carried[0],)
            padded = shapes + (carried[0] if step.near else carried[1],)
            grown = not step.near
        c: dict[str, Any] = {}
        if t.size > 1:
            motion = np.abs(np.diff(Q, axis=0)) @ geom.reach(seg_shapes)
            c["resolution"] = 0.5 * float(np.max(motion))
        status, message = seg.status, seg.message
        checks = []
        if table is not None:
            checks.append(_table_check(geom, table, seg_shapes, poses, t, seg.name, settings))
        if target is not None and step.object_shapes != OBJECT_NONE:
            mask = ~geom.is_finger if step.object_shapes == OBJECT_ARM else None
            checks.append(_target_check(target, shapes, poses[:, :len(shapes)], mask, t,
                                        seg.name, settings))
        if len(obstacles):
            checks.append(_obstacle_check(obstacles, padded, poses, t, seg.name, settings,
                                          grown))
        for record, failed in checks:
            c.update(record)
            if failed is not None and status == OK:
                status, message = failed
        status, message = _check_self(robot, seg.name, Q, t, status, message, c)
        out.append(Segment(seg.name, seg.t_start, seg.duration, seg.q_from, seg.q_to,
                           seg.velocity_limit, seg.acceleration_limit, seg.jerk_limit,
                           seg.near, seg.gripper, Clearance(**c), status, message, seg.ruckig))
    return out


def _samples(seg: Segment, settings: MotionSettings
             ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Times (s, from the segment's start) and configurations a segment is checked at."""
    if seg.is_hold or seg.duration == 0.0:
        t = np.zeros(1)
    else:
        dt = settings.check_step / float(np.max(seg.velocity_limit))
        t = np.linspace(0.0, seg.duration, int(np.ceil(seg.duration / dt)) + 1)
    return t, seg.states(t)[0]


#: a check's clearance record and, when its margin is broken, (status, message)
Check = tuple[dict[str, Any], tuple[str, str] | None]


def _table_check(geom: col.ArmGeometry, table: col.Obstacle, shapes: tuple[col.Shape, ...],
                 poses: NDArray[np.float64], t: NDArray[np.float64], name: str,
                 settings: MotionSettings) -> Check:
    """The segment's clearance record to the table and, when a shape breaks its margin,
    (status, message)."""
    margins = table_margins(geom, settings.table_margin, settings.arm_table_margin, len(shapes))
    groups = col.clearance_by_margin(table, shapes, poses, margins)
    _, d, i, k = min(groups, key=lambda g: g[1])  # the closest shape, for the record
    record = {"table": d, "table_shape": shapes[k].name, "table_time": float(t[i])}
    m, d, i, k = min(groups, key=lambda g: g[1] - g[0])  # the nearest to its margin
    if d >= m:
        return record, None
    return record, (S.TABLE_COLLISION, f"segment {name!r}: {shapes[k].name} is {d * 1e3:.1f} "
                                       f"mm from the table at t = {t[i]:.3f} s (margin "
                                       f"{m * 1e3:.1f} mm)")


def _target_check(target: col.BoxObstacle, shapes: tuple[col.Shape, ...],
                  poses: NDArray[np.float64], mask: NDArray[np.bool_] | None,
                  t: NDArray[np.float64], name: str, settings: MotionSettings) -> Check:
    """The segment's clearance record to the object and (status, message) on a breach."""
    d, i, k = col.clearance(target, shapes, poses, mask)
    if k < 0:
        return {}, None
    record = {"target": d, "target_shape": shapes[k].name, "target_time": float(t[i])}
    if d >= settings.object_margin:
        return record, None
    return record, (S.OBJECT_COLLISION, f"segment {name!r}: {shapes[k].name} is "
                                        f"{d * 1e3:.1f} mm from the object at t = {t[i]:.3f} "
                                        f"s (margin {settings.object_margin * 1e3:.1f} mm)")


def _obstacle_check(obstacles: Obstacles, shapes: tuple[col.Shape, ...],
                    poses: NDArray[np.float64], t: NDArray[np.float64], name: str,
                    settings: MotionSettings, grown: bool = False) -> Check:
    """The segment's clearance record to the nearest other obstacle and (status, message)
    when a shape (fingers and a carried object included) comes within the margin. With
    ``grown`` the last shape is a carried object grown by its pad: where the segment starts
    nearer than the margin (the pick left it there, checked as held) it must only not come
    nearer than it starts."""
    if len(shapes) == 0 or poses.shape[0] == 0 or not len(obstacles):
        return {}, None
    D, J = obstacles.shape_clearances(shapes, poses, horizon=OBSTACLE_RECORD_HORIZON)
    need = np.full(len(shapes), settings.obstacle_margin)
    if grown:
        need[-1] = min(need[-1], float(D[0, -1]) - 1e-9)
    i, k = np.unravel_index(int(np.argmin(D)), D.shape)
    d, j = float(D[i, k]), int(J[i, k])
    what = obstacles.name(j)
    record = {"obstacle": d, "obstacle_shape": shapes[k].name, "obstacle_name": what,
              "obstacle_time": float(t[i])}
    short = D - need
    if short.min() >= 0.0:
        return record, None
    i, k = np.unravel_index(int(np.argmin(short)), D.shape)
    d, what = float(D[i, k]), obstacles.name(int(J[i, k]))
    return record, (S.OBSTACLE_COLLISION, f"segment {name!r}: {shapes[k].name} is "
                                          f"{d * 1e3:.1f} mm from {what} at t = {t[i]:.3f} s "
                                          f"(margin {settings.obstacle_margin * 1e3:.1f} mm)")


def _check_self(robot: Robot, name: str, Q: NDArray[np.float64], t: NDArray[np.float64],
                status: str, message: str, c: dict[str, Any]) -> tuple[str, str]:
    """Self-collision of segment ``name``'s sampled configurations ``Q`` at times ``t`` (s);
    records the closest pair in ``c`` and gives the segment's status and message."""
    if self_collision_unavailable(robot) is not None:
        return status, message
    sc = self_collision(robot)
    r = sc.distances(Q, cutoff=SELF_MARGIN)
    i = int(np.argmin(r.distance))
    pair = r.names(i)
    if pair is None:
        return status, message
    d = float(r.distance[i])
    c.update(self_distance=d, self_pair=f"{pair[0]}/{pair[1]}", self_time=float(t[i]))
    if d < SELF_MARGIN and status == OK:
        return S.SELF_COLLISION, (f"segment {name!r}: {sc.why(Q[i], SELF_MARGIN)} at "
                                  f"t = {t[i]:.3f} s")
    return status, message
