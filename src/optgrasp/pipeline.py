"""The pick task as an explicit state machine over the pipeline's stages.

perceive -> select object -> plan grasp -> plan motion -> execute -> close
gripper -> lift -> verify. Each stage is one call of the public API; each way a
stage can fail is a named final state with its reason. Bad input raises
:class:`~optgrasp.errors.InvalidInput` before anything moves; everything that
can happen to valid input ends in a :class:`PickReport`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from optgrasp.collision.obstacles import scene_obstacles
from optgrasp.errors import BusError, InvalidInput, NoTableFound
from optgrasp.hardware.arm import GripperError
from optgrasp.hardware.samples import StopReport, check_rate


class PickState(StrEnum):
    """Stages of the pick task, then its final states (one success, one per failure)."""

    PERCEIVE = "perceive"
    SELECT_OBJECT = "select_object"
    PLAN_GRASP = "plan_grasp"
    PLAN_MOTION = "plan_motion"
    EXECUTE = "execute"
    CLOSE_GRIPPER = "close_gripper"
    LIFT = "lift"
    VERIFY = "verify"
    DONE = "done"
    PLANNED = "planned"
    NO_TABLE = "no_table"
    NO_OBJECT = "no_object"
    UNREACHABLE = "unreachable"
    TRAJECTORY_INVALID = "trajectory_invalid"
    BUS_ERROR = "bus_error"
    GRIPPER_FAILED = "gripper_failed"
    TRACKING_FAILED = "tracking_failed"
    VERIFY_FAILED = "verify_failed"


#: the failure state each stage ends in
_FAILS = {
    PickState.PERCEIVE: PickState.NO_TABLE,
    PickState.SELECT_OBJECT: PickState.NO_OBJECT,
    PickState.PLAN_GRASP: PickState.UNREACHABLE,
    PickState.PLAN_MOTION: PickState.TRAJECTORY_INVALID,
    PickState.EXECUTE: PickState.BUS_ERROR,
    PickState.CLOSE_GRIPPER: PickState.BUS_ERROR,
    PickState.LIFT: PickState.BUS_ERROR,
    PickState.VERIFY: PickState.VERIFY_FAILED,
}

#: the stages after which the arm may have moved
_MOVING = (PickState.EXECUTE, PickState.CLOSE_GRIPPER, PickState.LIFT, PickState.VERIFY)

SELECTIONS = ("nearest", "largest")

#: Justina's ready posture (rad): the hand raised in front of the chest, above table
#: height and behind the table's edge, approach forward. Moving there first from the
#: hanging rest posture lifts the hand over the edge instead of through it.
JUSTINA_READY = (-0.9, 0.2, 0.3, 2.0, 0.0, 0.5, 0.0)


@dataclass(frozen=True)
class StageResult:
    """One stage: whether it succeeded, why not, how long it took (s), what it produced."""

    stage: PickState
    ok: bool
    reason: str
    time_s: float
    result: Any = field(default=None, repr=False)


@dataclass(frozen=True)
class PickReport:
    """Outcome of :func:`pick`: the final state, its reason and every stage's result.

    ``cloud`` (in the base frame), ``scene``, ``plan``, ``trajectory`` and
    ``executions`` are the stages' outputs (``None`` where the task stopped
    earlier); poses in the base frame. ``grasp_index`` says which grasp the
    trajectory goes to: 0 the plan's best, k its ``alternatives[k - 1]`` (the next
    is tried when the motion to one collides). ``state`` is ``done`` after a pick,
    ``planned`` after a dry run without a driver, else the failure state. After the
    arm moved, ``arm_state`` is its state as measured when the task ended (None when it
    no longer answered), ``stop`` what stopped it after a failure (the driver's stop
    report, or why there is none) and ``gripper`` the fingers as last read back.
    """

    state: PickState
    reason: str
    stages: tuple[StageResult, ...]
    cloud: Any = None
    scene: Any = None
    object_index: int | None = None
    plan: Any = None
    grasp_index: int | None = None
    trajectory: Any = None
    executions: tuple[Any, ...] = ()
    settings: dict[str, Any] = field(default_factory=dict)
    arm_state: Any = None
    stop: Any = None
    gripper: Any = None

    @property
    def success(self) -> bool:
        return self.state is PickState.DONE

    @property
    def time_s(self) -> float:
        """Total time of the stages (s)."""
        return float(sum(s.time_s for s in self.stages))

    def stage(self, name: str | PickState) -> StageResult:
        """The result of one stage, by name."""
        for s in self.stages:
            if s.stage == name:
                return s
        raise InvalidInput(f"stage {str(name)!r} did not run; ran: "
                           f"{', '.join(s.stage.value for s in self.stages)}")


class _Fail(Exception):
    def __init__(self, reason: str, result: Any = None, state: PickState | None = None) -> None:
        super().__init__(reason)
        self.result = result
        self.state = state  # overrides the stage's failure state of _FAILS


#: largest gap (rad) between the measured arm and the start of the next segment: further
#: behind, the arm was stopped by something (the table, the object) and the pick ends
START_TOLERANCE = 0.1
#: least finger travel (rad) toward the closed angle that counts as a closing gripper
FINGER_TRAVEL = 0.05


class _Run:
    """Runs stages in order and records each one's result and time."""

    def __init__(self) -> None:
        self.stages: list[StageResult] = []

    def __call__(self, stage: PickState, fn, *args, **kwargs):
        t0 = time.perf_counter()
        try:
            out = fn(*args, **kwargs)
        except _Fail as exc:
            self.stages.append(StageResult(stage, False, str(exc), time.perf_counter() - t0,
                                           exc.result))
            raise
        self.stages.append(StageResult(stage, True, "", time.perf_counter() - t0, out))
        return out


def select_object(scene, how: str | int = "nearest", reference: NDArray | None = None) -> int:
    """Index of the object to pick: ``"nearest"`` to ``reference`` (base frame, horizontal
    distance; default the base origin), ``"largest"`` (most points), or an index."""
    n = len(scene.objects)
    if isinstance(how, (int, np.integer)) and not isinstance(how, bool):
        if not 0 <= how < n:
            raise _Fail(f"object index {how} out of range: the scene has {n} objects")
        return int(how)
    if how not in SELECTIONS:
        raise InvalidInput(f"object selection must be an index or one of {SELECTIONS}, "
                           f"got {how!r}")
    if n == 0:
        raise _Fail("the table holds no object")
    if how == "largest":
        return int(np.argmax([len(o.indices) for o in scene.objects]))
    ref = np.zeros(3) if reference is None else np.asarray(reference, float)
    d = [np.hypot(*(o.box_centre[:2] - ref[:2])) for o in scene.objects]
    return int(np.argmin(d))


def table_box(plane, cloud, thickness: float = 0.04) -> tuple[NDArray[np.float64],
                                                              NDArray[np.float64]]:
    """The table top as a box (4x4 frame at its centre, full extents in m) from the
    plane's inliers in ``cloud``: their minimum-area rectangle in the plane, ``thickness``
    below it (the cloud's frame)."""
    from optgrasp.perception.orientation import min_area_rectangle, plane_basis

    pts = cloud.flat[plane.inliers.reshape(-1)]
    n = np.asarray(plane.normal, float)
    e1, e2 = plane_basis(n)
    rect = min_area_rectangle(np.stack([pts @ e1, pts @ e2], axis=1))
    c, s = np.cos(rect.angle), np.sin(rect.angle)
    x = c * e1 + s * e2
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(n, x), n])
    on_plane = rect.centre[0] * e1 + rect.centre[1] * e2 - plane.offset * n
    T[:3, 3] = on_plane - 0.5 * thickness * n
    return T, np.array([rect.length, rect.width, thickness])


def pick(robot, cloud, *, driver=None, T_base_camera: NDArray | None = None,
         select: str | int = "nearest", q_start=None, q_ready=None, planner=None, weights=None,
         gripper=None, planner_settings=None, motion_settings=None, rate_hz: float = 100.0,
         verify_tolerance: float = 0.05, retreat: float = 0.10, above: float = 0.10,
         perceive_options: dict | None = None) -> PickReport:
    """Run the pick task on ``cloud`` with ``robot``.

    A camera-frame cloud needs ``T_base_camera`` (4x4, e.g. ``robot.camera_pose(pan,
    tilt)``). ``driver`` is a connected :class:`~optgrasp.hardware.arm.ArmDriver`
    (real or simulated chain); without one the task stops after motion planning
    in state ``plan_motion`` (nothing to execute). ``q_start`` defaults to the
    driver's measured position, else zero. ``planner`` chooses the grasp (default
    :func:`~optgrasp.grasp.planner.plan_grasp`; the baselines ``plan_thesis`` and
    ``plan_position_only`` take the same arguments). The arm passes through ``q_ready``
    (default: :data:`JUSTINA_READY` on Justina, none elsewhere) on its way to the
    pre-grasp; when that straight route collides, the motion is tried again through
    the pre-grasp pose raised by ``above`` m, then along a searched collision-free
    route (:func:`~optgrasp.motion.route.find_route`), and then with the plan's
    alternative grasps. After the lift the object is carried ``retreat`` m back toward
    the body (or stays at the lift pose when that move collides). ``verify_tolerance``
    (rad) bounds the final tracking error.
    """
    from optgrasp.grasp.planner import plan_grasp
    from optgrasp.motion.trajectory import Waypoint
    from optgrasp.perception import PointCloud, perceive
    from optgrasp.perception.table import robot_table_prior

    if not isinstance(cloud, PointCloud):
        raise InvalidInput(f"cloud must be a PointCloud, got {type(cloud).__name__}")
    cloud = _in_base_frame(cloud, T_base_camera)
    rate_hz = check_rate(rate_hz)
    settings = {"select": select, "rate_hz": rate_hz, "verify_tolerance": verify_tolerance,
                "executed": driver is not None}
    run = _Run()
    out: dict[str, Any] = {"cloud": cloud}
    if q_start is None:
        try:
            q_start = driver.read_state().q if driver is not None else np.zeros(robot.nq)
        except BusError as exc:
            return _report(PickState.BUS_ERROR, f"reading the arm's start position: {exc}", run,
                           out, settings)
    q_start = robot.check_q(q_start, "q_start")
    if q_ready is None and robot.arm is not None:
        q_ready = JUSTINA_READY
    via = () if q_ready is None else (Waypoint(robot.check_q(q_ready, "q_ready"), "ready"),)

    def do_perceive():
        try:
            # the table is looked for where this robot's arm can work (its table prior)
            options = {"table_prior": robot_table_prior(robot), **(perceive_options or {})}
            return perceive(cloud, **options)
        except NoTableFound as exc:
            raise _Fail(str(exc)) from None

    def do_plan_grasp(scene, obj):
        return _feasible(planner or plan_grasp, robot, obj, scene, weights=weights,
                         gripper=gripper, q_current=q_start, settings=planner_settings,
                         **_obstacles(planner, out, scene, cloud, obj))

    ex = _Execution(robot, driver, rate_hz, verify_tolerance, out)
    try:
        out["scene"] = scene = run(PickState.PERCEIVE, do_perceive)
        out["object_index"] = k = run(PickState.SELECT_OBJECT, select_object, scene, select,
                                      robot.dh_base_pose[:3, 3] if robot.arm else None)
        obj = scene.objects[k]
        out["plan"] = plan = run(PickState.PLAN_GRASP, do_plan_grasp, scene, obj)
        out["trajectory"] = run(PickState.PLAN_MOTION, _plan_pick_motion, robot, q_start, via,
                                plan, scene, obj, cloud, retreat, above, motion_settings, out)
        if driver is None:
            return _report(PickState.PLANNED, "planned; no driver to execute on", run, out,
                           settings)
        out["executions"] = run(PickState.EXECUTE, ex.stream, _before_close(out["trajectory"]))
        run(PickState.CLOSE_GRIPPER, ex.close)
        out["executions"] += run(PickState.LIFT, ex.stream, _after_close(out["trajectory"]))
        run(PickState.VERIFY, ex.verify)
    except _Fail as exc:
        return _failure_report(exc, run, out, driver, settings)
    out["arm_state"] = run.stages[-1].result
    return _report(PickState.DONE, "object picked and lifted", run, out, settings)


def _feasible(planner, robot, obj, scene, **options):
    """``planner``'s grasp plan of ``obj``; a _Fail with the planner's reasons when it has
    none."""
    plan = planner(robot, obj, scene, **options)
    if not plan.success:
        why = "; ".join(f"{k}: {v}" for k, v in plan.reasons.items()) or "no feasible grasp"
        raise _Fail(f"no feasible grasp ({why})", plan)
    return plan


def _obstacles(planner, out: dict, scene, cloud, obj) -> dict:
    """The scene's other objects and unexplained points around ``obj`` (base frame), kept
    in ``out["obstacles"]`` for the motion; as ``plan_grasp``'s option (the baselines, a
    given ``planner``, take none)."""
    out["obstacles"] = scene_obstacles(scene, cloud, obj)
    return {} if planner is not None else {"obstacles": out["obstacles"]}


def _in_base_frame(cloud, T_base_camera):
    """``cloud`` in the base frame (a camera-frame cloud needs ``T_base_camera``, 4x4)."""
    if cloud.frame == "base":
        return cloud
    if T_base_camera is None:
        raise InvalidInput(f"the cloud is in the {cloud.frame!r} frame: pass T_base_camera "
                           "(e.g. robot.camera_pose(pan, tilt))")
    return cloud.transform(T_base_camera)


def _failure_report(exc: _Fail, run: _Run, out: dict, driver, settings: dict) -> PickReport:
    """The report of a pick that failed in its last stage, with what that stage left and,
    once the arm may have moved, the arm's state as measured now."""
    failed = run.stages[-1].stage
    if failed in (PickState.EXECUTE, PickState.LIFT) and exc.result:
        out["executions"] = tuple(out.get("executions", ())) + tuple(exc.result)
    elif failed is PickState.PLAN_GRASP:
        out["plan"] = exc.result  # the infeasible plan, with its reasons
    elif failed is PickState.PLAN_MOTION:
        out["trajectory"] = exc.result  # the last route tried, with its collision
    state, reason = exc.state or _FAILS[failed], str(exc)
    if driver is not None and failed in _MOVING:
        out["arm_state"] = _measured(driver)
        if out["arm_state"] is None:
            reason += "; the arm does not answer: its state is unknown"
    return _report(state, reason, run, out, settings)


def _plan_pick_motion(robot, q_start, via, plan, scene, obj, cloud, retreat: float, above: float,
                      motion_settings, out: dict):
    """The pick's trajectory: for each grasp (the plan's best, then its alternatives) the
    route through ``via``, then through the pre-grasp raised by ``above`` m, then a searched
    one, each with the retreat and else without it, past ``out["obstacles"]`` (if any);
    ``out["grasp_index"]`` says which grasp."""
    from optgrasp.motion.trajectory import Waypoint, plan_motion

    table = table_box(scene.plane, cloud)
    obstacles = out.get("obstacles")
    failures = []
    for k, grasp in enumerate((plan, *plan.alternatives)):
        q_retreat = retreat_configuration(robot, grasp, retreat)
        q_above = raised_configuration(robot, grasp.pregrasp_pose, grasp.q_pregrasp, above)
        routes = [via] + ([via + (Waypoint(q_above, "above"),)] if q_above is not None else [])
        transit_blocked = False
        while routes:
            route = routes.pop(0)
            for q_ret in (q_retreat, grasp.q_lift):
                traj = plan_motion(robot, q_start, grasp, table=table, target=obj,
                                   obstacles=obstacles, q_retreat=q_ret, via=route,
                                   settings=motion_settings)
                if traj.success:
                    out["grasp_index"] = k
                    return traj
                failures.append(f"{grasp.label} via {'+'.join(w.name for w in route) or 'none'}"
                                f"{'' if q_ret is q_retreat else ' without the retreat'}: "
                                f"{traj.status}: {traj.message}")
                if _failed_segment(traj) != "retreat":
                    break  # staying at the lift pose cannot help
            transit_blocked |= _blocked_in_transit(traj, route)
            if not routes and transit_blocked:
                searched = _searched_route(robot, q_start, via, grasp, table, obj,
                                           motion_settings, obstacles)
                if isinstance(searched, str):
                    failures.append(f"{grasp.label} via a searched route: {searched}")
                else:
                    routes.append(searched)
                    transit_blocked = False
    raise _Fail("no collision-free motion for any grasp (" + "; ".join(failures) + ")", traj)


class _Execution:
    """The pick's steps on the arm: stream segments, close the gripper, verify; a failure
    holds the arm and keeps what the driver reported in ``out``."""

    def __init__(self, robot, driver, rate_hz: float, verify_tolerance: float,
                 out: dict) -> None:
        self.robot, self.driver, self.out = robot, driver, out
        self.rate_hz, self.verify_tolerance = rate_hz, verify_tolerance

    def halt(self) -> None:
        """Hold the arm after a failure and keep the driver's stop report."""
        try:
            self.out["stop"] = self.driver.stop(torque_off=False)
        except BusError as exc:
            self.out["stop"] = f"stop failed: {exc}"

    def gripper_failed(self, what: str, exc: BusError, reports=None):
        """The _Fail of a gripper fault: gripper_failed while the arm still answers."""
        self.out["gripper"] = getattr(exc, "state", self.out.get("gripper"))
        self.halt()
        alive = isinstance(exc, GripperError) and _measured(self.driver) is not None
        text = str(exc) if isinstance(exc, GripperError) else f"gripper: {exc}"
        return _Fail(f"{what}{text}", reports,
                     PickState.GRIPPER_FAILED if alive else PickState.BUS_ERROR)

    def stream(self, names: tuple[str, ...]):
        reports = []
        for seg in self.out["trajectory"].segments:
            if seg.name not in names:
                continue
            if seg.gripper is not None and seg.gripper.action == "open":
                try:  # issued at the segment's start, before it moves
                    self.out["gripper"] = self.driver.open_gripper()
                except BusError as exc:
                    raise self.gripper_failed(f"{seg.name}: ", exc, tuple(reports)) from None
            if seg.is_hold or seg.duration <= 0.0:
                continue
            t, q, qd = _sample_segment(seg, 1.0 / self.rate_hz, self.robot.lower, self.robot.upper)
            try:
                measured = self.driver.read_state().q
            except BusError as exc:
                self.halt()
                raise _Fail(f"{seg.name}: state read: {exc}", tuple(reports)) from None
            gap = np.abs(measured - q[0])
            if gap.max() > START_TOLERANCE:
                j = int(np.argmax(gap))
                self.halt()
                raise _Fail(f"{seg.name}: the arm is {gap[j]:.3f} rad behind the trajectory on "
                            f"{self.robot.joint_names[j]} (tolerance {START_TOLERANCE} rad): it "
                            "was held back, by the table or the object?", tuple(reports),
                            PickState.TRACKING_FAILED)
            try:
                rep = self.driver.execute_samples(t, q, qd, rate_hz=self.rate_hz)
            except BusError as exc:
                self.halt()
                raise _Fail(f"{seg.name}: {exc}", tuple(reports)) from None
            except InvalidInput as exc:  # the arm moved off the start between the two reads
                self.halt()
                raise _Fail(f"{seg.name}: {exc}", tuple(reports),
                            PickState.TRACKING_FAILED) from None
            reports.append(rep)
            if not rep.ok:
                self.out["stop"] = _stop_of(rep)
                raise _Fail(f"{seg.name}: {rep.status}: {rep.error}", tuple(reports),
                            PickState.TRACKING_FAILED if rep.status == "tracking_error" else None)
        return tuple(reports)

    def close(self):
        try:
            before = self.driver.close_gripper()
            self.driver.wait(self.out["trajectory"].settings.gripper_time)
            after = self.driver.read_gripper()
        except BusError as exc:
            raise self.gripper_failed("", exc) from None
        self.out["gripper"] = after
        why = _fingers_not_closing(self.driver, before, after)
        if why:
            self.halt()
            raise _Fail(f"gripper: {why}", after, PickState.GRIPPER_FAILED)
        return after

    def verify(self):
        q_goal = self.out["trajectory"].segments[-1].q_to
        try:
            state = self.driver.read_state()
        except BusError as exc:
            raise _Fail(f"state read: {exc}") from None
        err = np.abs(state.q - q_goal)
        if err.max() > self.verify_tolerance:
            j = int(np.argmax(err))
            raise _Fail(f"arm at {state.q[j]:.3f} rad on {self.robot.joint_names[j]}, "
                        f"{err[j]:.3f} rad from the planned {q_goal[j]:.3f}", state)
        return state


def _stop_of(rep):
    """The stop after a failed execution, as a StopReport."""
    unconfirmed = tuple(getattr(rep, "stop_unconfirmed", ()))
    servos = tuple(getattr(rep, "servos", ()))
    confirmed = tuple(s.id for s in servos if s.id not in unconfirmed)
    return StopReport(rep.stop_action or "none", confirmed, unconfirmed, servos)


def _measured(driver):
    """The arm's state as read now, or None when it does not answer."""
    try:
        return driver.read_state()
    except BusError:
        return None


def _fingers_not_closing(driver, before, after) -> str:
    """Why the fingers read back after the close did not close ('' when they did): each
    must have moved FINGER_TRAVEL toward the closed angle or reached it."""
    if before is None or after is None:
        return "the driver did not read the fingers back"
    closed = driver.servo_map.gripper.closed_rad
    stuck = [sid for sid, a in after.angle.items()
             if abs(a - closed) > FINGER_TRAVEL
             and abs(before.angle.get(sid, a) - closed) - abs(a - closed) < FINGER_TRAVEL]
    if not after.ok or stuck:
        bad = [f"ID {s.id} {s.health.value}" for s in after.servos if s.health != "ok"]
        bad += [f"ID {sid} at {after.angle[sid]:.3f} rad, not closing toward {closed:.3f} rad"
                for sid in stuck]
        return "the fingers did not close: " + ", ".join(bad)
    return ""


def _failed_segment(traj) -> str | None:
    """Name of the first segment of ``traj`` that failed its checks, if any."""
    return next((seg.name for seg in traj.segments if seg.status != "ok"), None)


def _blocked_in_transit(traj, route) -> bool:
    """Whether ``traj`` collides on its way to the pre-grasp (a via segment or the approach)."""
    names = {w.name for w in route} | {"approach"}
    return any(seg.status in ("table_collision", "object_collision", "obstacle_collision")
               and seg.name in names
               for seg in traj.segments)


def _searched_route(robot, q_start, via, grasp, table, obj, motion_settings, obstacles=None):
    """``via`` followed by the via points of a collision-free route (RRT-Connect) from its
    last configuration (or ``q_start``) to the grasp's pre-grasp; the reason as a string
    when there is none."""
    from optgrasp.motion.route import find_route
    from optgrasp.motion.trajectory import Waypoint

    q_from = via[-1].q if via else q_start
    found = find_route(robot, q_from, grasp.q_pregrasp, table=table, target=obj,
                       obstacles=obstacles, motion=motion_settings)
    if not found.success:
        return found.message
    if len(found.vias) == 0:
        return "the straight move to the pre-grasp is clear; the collision is in a later segment"
    return tuple(via) + tuple(Waypoint(q, f"route{i + 1}") for i, q in enumerate(found.vias))


def _shifted_configuration(robot, pose, q_seed, offset) -> NDArray[np.float64] | None:
    """A configuration for ``pose`` translated by ``offset`` (m, base frame): followed
    from ``q_seed`` by the differential solver, else the lowest-cost one; None when the
    pose has no solution."""
    from optgrasp.ik.solve import solve_ik

    T = np.array(pose, dtype=float)
    T[:3, 3] += offset
    for method in ("qp", "auto"):
        res = solve_ik(robot, T, method=method, seed=q_seed)
        if res.success:
            return res.q
    return None


def retreat_configuration(robot, grasp, distance: float = 0.10) -> NDArray[np.float64]:
    """Where to carry the lifted object: the lift pose drawn ``distance`` (m) back toward
    the robot's body (base -x, height kept), or half as far when that has no solution;
    the lift configuration itself when neither has."""
    for d in (distance, distance / 2):
        q = _shifted_configuration(robot, grasp.lift_pose, grasp.q_lift, (-d, 0.0, 0.0))
        if q is not None:
            return q
    return np.array(grasp.q_lift, dtype=float)


def raised_configuration(robot, pose, q_seed, height: float = 0.10) -> NDArray[np.float64] | None:
    """``pose`` raised by ``height`` (m, base z), or half as much when that is out of
    reach, solved near ``q_seed``: a via point that brings the hand down onto the
    pre-grasp from above; None when neither has a solution."""
    for h in (height, height / 2):
        q = _shifted_configuration(robot, pose, q_seed, (0.0, 0.0, h))
        if q is not None:
            return q
    return None


def _before_close(traj) -> tuple[str, ...]:
    names = [s.name for s in traj.segments]
    k = next(i for i, s in enumerate(traj.segments) if s.gripper is not None
             and s.gripper.action == "close")
    return tuple(names[:k])


def _after_close(traj) -> tuple[str, ...]:
    names = [s.name for s in traj.segments]
    return tuple(names[len(_before_close(traj)) + 1:])


def _sample_segment(seg, dt: float, lower, upper):
    """Samples of ``seg`` every ``dt`` s; positions clipped to the joint limits, which
    ruckig's end states can pass by a rounding step."""
    n = max(int(np.ceil(seg.duration / dt)), 1)
    t = np.linspace(0.0, seg.duration, n + 1)
    q, qd = seg.states(t)[:2]
    return t, np.clip(q, lower, upper), qd


def _report(state: PickState, reason: str, run: _Run, out: dict, settings: dict) -> PickReport:
    return PickReport(state=state, reason=reason, stages=tuple(run.stages),
                      cloud=out.get("cloud"), scene=out.get("scene"),
                      object_index=out.get("object_index"),
                      plan=out.get("plan"), grasp_index=out.get("grasp_index"),
                      trajectory=out.get("trajectory"),
                      executions=tuple(out.get("executions", ())), settings=settings,
                      arm_state=out.get("arm_state"), stop=out.get("stop"),
                      gripper=out.get("gripper"))
