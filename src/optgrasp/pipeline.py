"""The pick task as an explicit state machine over the pipeline's stages.

perceive -> select object -> plan grasp -> plan motion -> execute -> close
gripper -> lift -> verify. Each stage is one call of the public API; each way a
stage can fail is a named final state with its reason. On a driver that measures the
fingers' gap (:attr:`~optgrasp.hardware.samples.GripperState.width`) the close and the
verify also check that the fingers hold something as wide as the planned grasp. Bad input raises
:class:`~optgrasp.errors.InvalidInput` before anything moves; everything that
can happen to valid input ends in a :class:`PickReport`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from enum import StrEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from optgrasp.collision.geometry import as_box
from optgrasp.collision.obstacles import Obstacles, box_obstacle, scene_obstacles
from optgrasp.errors import BusError, InvalidInput, NoTableFound
from optgrasp.grasp.place import HeldObject
from optgrasp.grasp.planner import plan_grasp
from optgrasp.hardware.arm import GripperError
from optgrasp.hardware.driver import Driver
from optgrasp.hardware.samples import (
    START_TOLERANCE,
    ExecutionStatus,
    ServoHealth,
    StopAction,
    StopReport,
    check_rate,
)
from optgrasp.motion.pick_motion import plan_pick_motion
from optgrasp.motion.settings import MotionSettings
from optgrasp.motion.trajectory import Waypoint
from optgrasp.perception import PointCloud, perceive
from optgrasp.perception.scene import rank_objects
from optgrasp.perception.table import robot_table_prior, table_box
from optgrasp.profile import profile_of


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
    NOT_HELD = "not_held"  # the measured finger gap says the fingers hold nothing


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


#: least finger travel (rad) toward the closed angle that counts as a closing gripper
FINGER_TRAVEL = 0.05
#: a measured finger gap (m) this small holds nothing: the fingertips (nearly) met
EMPTY_GAP = 0.005
#: a measured gap under this fraction of the planned one (the object's box across the
#: fingers) does not hold the object either: the fingers closed past where its faces were
HOLD_FRACTION = 0.4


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
    """Index of the object to pick: an index, or the first of
    :func:`~optgrasp.perception.scene.rank_objects` (``"nearest"`` to ``reference``, base
    frame, or ``"largest"``)."""
    n = len(scene.objects)
    if isinstance(how, (int, np.integer)) and not isinstance(how, bool):
        if not 0 <= how < n:
            raise _Fail(f"object index {how} out of range: the scene has {n} objects")
        return int(how)
    order = rank_objects(scene.objects, how, reference)
    if n == 0:
        raise _Fail("the table holds no object")
    return order[0]


@dataclass(frozen=True)
class PickConfig:
    """Settings of :func:`pick`.

    ``select``: the object (an index, or a ranking of
    :func:`~optgrasp.perception.scene.rank_objects`); ``q_ready`` (rad): the posture passed
    on the way to the pre-grasp (None: the robot profile's, :data:`~optgrasp.profile.JUSTINA_READY`
    on Justina, none elsewhere); ``planner``: chooses the grasp (default
    :func:`~optgrasp.grasp.planner.plan_grasp`; the baselines ``plan_thesis`` and
    ``plan_position_only`` take the same arguments) with ``weights``, ``gripper`` and
    ``planner_settings``; ``motion_settings`` for the trajectory; ``rate_hz`` of the streamed
    samples; ``verify_tolerance`` (rad) bounds the final tracking error; ``retreat`` and
    ``above`` (m): see :func:`~optgrasp.motion.pick_motion.plan_pick_motion`;
    ``perceive_options`` go to :func:`~optgrasp.perception.perceive`; ``avoid_obstacles``:
    the grasp (default planner) and the motion keep clear of the scene's other objects and
    of the points no object explains (False: only the table and the target count, as
    before clutter was modelled); ``fixtures``: known solid boxes beside the table
    (``.frame``/``.extents``, base frame; e.g. a bin's walls) that the grasp and the
    motion always keep clear of.
    """

    select: str | int = "nearest"
    q_ready: Any = None
    planner: Callable[..., Any] | None = None
    weights: Any = None
    gripper: Any = None
    planner_settings: Any = None
    motion_settings: MotionSettings | None = None
    rate_hz: float = 100.0
    verify_tolerance: float = 0.05
    retreat: float = 0.10
    above: float = 0.10
    perceive_options: dict[str, Any] | None = None
    avoid_obstacles: bool = True
    fixtures: tuple[Any, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "rate_hz", check_rate(self.rate_hz))
        if not isinstance(self.fixtures, (tuple, list)):
            raise InvalidInput(f"fixtures must be a tuple of boxes, got "
                               f"{type(self.fixtures).__name__}")
        object.__setattr__(self, "fixtures", tuple(
            as_box(b, f"fixtures[{i}]") for i, b in enumerate(self.fixtures)))
        if not isinstance(self.avoid_obstacles, bool):
            raise InvalidInput(f"avoid_obstacles must be True or False, got "
                               f"{self.avoid_obstacles!r}")
        for name in ("verify_tolerance", "retreat", "above"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v < 0 or (name == "verify_tolerance" and v == 0):
                low = "> 0" if name == "verify_tolerance" else ">= 0"
                raise InvalidInput(f"{name} must be a finite number {low}, got {v!r}")

    @classmethod
    def of(cls, config: PickConfig | None, options: dict[str, Any]) -> PickConfig:
        """``config`` (default settings when None) with ``options`` replacing its fields;
        InvalidInput naming an unknown option."""
        base = config if config is not None else cls()
        if not isinstance(base, cls):
            raise InvalidInput(f"config must be a PickConfig, got {type(base).__name__}")
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(options) - names)
        if unknown:
            raise InvalidInput(f"unknown pick option(s) {unknown}; the options are "
                               f"{sorted(names)}")
        return replace(base, **options) if options else base


@dataclass
class _Record:
    """What the pick's stages produced so far (the fields of its report)."""

    cloud: Any = None
    scene: Any = None
    object_index: int | None = None
    plan: Any = None
    grasp_index: int | None = None
    trajectory: Any = None
    obstacles: Obstacles | None = None
    executions: tuple[Any, ...] = ()
    arm_state: Any = None
    stop: Any = None
    gripper: Any = None


def pick(robot, cloud, *, driver: Driver | None = None, T_base_camera: NDArray | None = None,
         q_start=None, config: PickConfig | None = None, **options) -> PickReport:
    """Run the pick task on ``cloud`` with ``robot``: perceive, select, plan the grasp and
    the motion, and on a ``driver`` (any :class:`~optgrasp.hardware.driver.Driver`: the
    servo chain, the MuJoCo arm, a recording one) execute, close, lift and verify.

    A camera-frame cloud needs ``T_base_camera`` (4x4, e.g. ``robot.camera_pose(pan,
    tilt)``). Without a driver the task ends ``planned`` after motion planning.
    ``q_start`` defaults to the driver's measured position, else zero. ``config`` (a
    :class:`PickConfig`) holds the settings; keyword ``options`` replace its fields
    (``pick(robot, cloud, select="largest")``).
    """
    cfg = PickConfig.of(config, options)
    if not isinstance(cloud, PointCloud):
        raise InvalidInput(f"cloud must be a PointCloud, got {type(cloud).__name__}")
    record = _Record(cloud=_in_base_frame(cloud, T_base_camera))
    settings = {"select": cfg.select, "rate_hz": cfg.rate_hz,
                "verify_tolerance": cfg.verify_tolerance, "executed": driver is not None}
    run = _Run()
    if q_start is None:
        try:
            q_start = driver.read_state().q if driver is not None else np.zeros(robot.nq)
        except BusError as exc:
            return _report(PickState.BUS_ERROR, f"reading the arm's start position: {exc}", run,
                           record, settings)
    q_start = robot.check_q(q_start, "q_start")
    q_ready = profile_of(robot).ready if cfg.q_ready is None else cfg.q_ready
    via = () if q_ready is None else (Waypoint(robot.check_q(q_ready, "q_ready"), "ready"),)
    stages = _Stages(robot, cfg, q_start, via, record)
    ex = _Execution(robot, driver, cfg.rate_hz, cfg.verify_tolerance, record)
    try:
        record.scene = scene = run(PickState.PERCEIVE, stages.perceive)
        record.object_index = k = run(PickState.SELECT_OBJECT, select_object, scene, cfg.select,
                                      robot.arm_origin)
        record.plan = run(PickState.PLAN_GRASP, stages.plan_grasp, scene.objects[k])
        record.trajectory = run(PickState.PLAN_MOTION, stages.plan_motion, scene.objects[k])
        if driver is None:
            return _report(PickState.PLANNED, "planned; no driver to execute on", run, record,
                           settings)
        record.executions = run(PickState.EXECUTE, ex.stream, _before_close(record.trajectory))
        run(PickState.CLOSE_GRIPPER, ex.close)
        record.executions += run(PickState.LIFT, ex.stream, _after_close(record.trajectory))
        run(PickState.VERIFY, ex.verify)
    except _Fail as exc:
        return _failure_report(exc, run, record, driver, settings)
    record.arm_state = run.stages[-1].result
    return _report(PickState.DONE, "object picked and lifted", run, record, settings)


class _Stages:
    """The planning stages of a pick, each one call that returns its result or raises _Fail."""

    def __init__(self, robot, cfg: PickConfig, q_start, via, record: _Record) -> None:
        self.robot, self.cfg, self.q_start, self.via, self.record = robot, cfg, q_start, via, \
            record

    def perceive(self):
        try:
            # the table is looked for where this robot's arm can work (its table prior)
            options = {"table_prior": robot_table_prior(self.robot),
                       **(self.cfg.perceive_options or {})}
            return perceive(self.record.cloud, **options)
        except NoTableFound as exc:
            raise _Fail(str(exc)) from None

    def plan_grasp(self, obj):
        """The grasp of ``obj``, clear of the scene's other objects and of the points no
        object explains (base frame; the baselines, or a given planner, take none)."""
        cfg, record = self.cfg, self.record
        # none: an empty set, so that the planner does not derive them from the scene
        seen = (scene_obstacles(record.scene, record.cloud, obj).items
                if cfg.avoid_obstacles else ())
        record.obstacles = Obstacles([*seen, *(box_obstacle(b, name=f"fixture {i + 1}")
                                               for i, b in enumerate(cfg.fixtures))])
        extra = {} if cfg.planner is not None else {"obstacles": record.obstacles}
        return _feasible(cfg.planner or plan_grasp, self.robot, obj, record.scene,
                         weights=cfg.weights, gripper=cfg.gripper, q_current=self.q_start,
                         settings=cfg.planner_settings, **extra)

    def plan_motion(self, obj):
        table = table_box(self.record.scene.plane, self.record.cloud)
        found = plan_pick_motion(self.robot, self.q_start, self.record.plan, table=table,
                                 target=obj, obstacles=self.record.obstacles, via=self.via,
                                 retreat=self.cfg.retreat,
                                 above=self.cfg.above, settings=self.cfg.motion_settings)
        if not found.success:
            raise _Fail(found.reason, found.trajectory)
        self.record.grasp_index = found.grasp_index
        return found.trajectory


def _feasible(planner, robot, obj, scene, **options):
    """``planner``'s grasp plan of ``obj``; a _Fail with the planner's reasons when it has
    none."""
    plan = planner(robot, obj, scene, **options)
    if not plan.success:
        why = "; ".join(f"{k}: {v}" for k, v in plan.reasons.items()) or "no feasible grasp"
        raise _Fail(f"no feasible grasp ({why})", plan)
    return plan


def _in_base_frame(cloud, T_base_camera):
    """``cloud`` in the base frame (a camera-frame cloud needs ``T_base_camera``, 4x4)."""
    if cloud.frame == "base":
        return cloud
    if T_base_camera is None:
        raise InvalidInput(f"the cloud is in the {cloud.frame!r} frame: pass T_base_camera "
                           "(e.g. robot.camera_pose(pan, tilt))")
    return cloud.transform(T_base_camera)


def _failure_report(exc: _Fail, run: _Run, record: _Record, driver,
                    settings: dict) -> PickReport:
    """The report of a pick that failed in its last stage, with what that stage left and,
    once the arm may have moved, the arm's state as measured now."""
    failed = run.stages[-1].stage
    if failed in (PickState.EXECUTE, PickState.LIFT) and exc.result:
        record.executions = tuple(record.executions) + tuple(exc.result)
    elif failed is PickState.PLAN_GRASP:
        record.plan = exc.result  # the infeasible plan, with its reasons
    elif failed is PickState.PLAN_MOTION:
        record.trajectory = exc.result  # the last route tried, with its collision
    state, reason = exc.state or _FAILS[failed], str(exc)
    if driver is not None and failed in _MOVING:
        record.arm_state = _measured(driver)
        if record.arm_state is None:
            reason += "; the arm does not answer: its state is unknown"
    return _report(state, reason, run, record, settings)


class _Execution:
    """The pick's steps on the arm: stream segments, close the gripper, verify; a failure
    holds the arm and keeps what the driver reported in the record."""

    def __init__(self, robot, driver: Driver | None, rate_hz: float, verify_tolerance: float,
                 record: _Record) -> None:
        self.robot, self.driver, self.out = robot, driver, record
        self.rate_hz, self.verify_tolerance = rate_hz, verify_tolerance

    def halt(self) -> None:
        """Hold the arm after a failure and keep the driver's stop report."""
        try:
            self.out.stop = self.driver.stop(torque_off=False)
        except BusError as exc:
            self.out.stop = f"stop failed: {exc}"

    def gripper_failed(self, what: str, exc: BusError, reports=None):
        """The _Fail of a gripper fault: gripper_failed while the arm still answers."""
        self.out.gripper = getattr(exc, "state", self.out.gripper)
        self.halt()
        alive = isinstance(exc, GripperError) and _measured(self.driver) is not None
        text = str(exc) if isinstance(exc, GripperError) else f"gripper: {exc}"
        return _Fail(f"{what}{text}", reports,
                     PickState.GRIPPER_FAILED if alive else PickState.BUS_ERROR)

    def stream(self, names: tuple[str, ...]):
        reports = []
        for seg in self.out.trajectory.segments:
            if seg.name not in names:
                continue
            if seg.gripper is not None and seg.gripper.action == "open":
                try:  # issued at the segment's start, before it moves
                    self.out.gripper = self.driver.open_gripper(width=seg.gripper.width)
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
                self.out.stop = _stop_of(rep)
                raise _Fail(f"{seg.name}: {rep.status}: {rep.error}", tuple(reports),
                            PickState.TRACKING_FAILED
                            if rep.status is ExecutionStatus.TRACKING_ERROR else None)
        return tuple(reports)

    def close(self):
        try:
            before = self.driver.close_gripper()
            self.driver.wait(self.out.trajectory.settings.gripper_time)
            after = self.driver.read_gripper()
        except BusError as exc:
            raise self.gripper_failed("", exc) from None
        self.out.gripper = after
        why = _fingers_not_closing(self.driver, before, after)
        if why:
            self.halt()
            raise _Fail(f"gripper: {why}", after, PickState.GRIPPER_FAILED)
        self.check_held("at the close")
        return after

    def check_held(self, when: str) -> None:
        """_Fail NOT_HELD when the fingers' measured gap (last read back) is under
        :data:`EMPTY_GAP` or :data:`HOLD_FRACTION` of the planned one; nothing without a
        measured gap."""
        gap = getattr(self.out.gripper, "width", None)
        if gap is None:
            return
        planned = planned_grip_width(self.out)
        if holds_object(gap, planned):
            return
        self.halt()
        raise _Fail(f"gripper: {when} the fingers are {gap * 1e3:.0f} mm apart, the grasp "
                    f"closes across {planned * 1e3:.0f} mm of the object: they hold nothing",
                    self.out.gripper, PickState.NOT_HELD)

    def verify(self):
        q_goal = self.out.trajectory.segments[-1].q_to
        try:
            state = self.driver.read_state()
        except BusError as exc:
            raise _Fail(f"state read: {exc}") from None
        err = np.abs(state.q - q_goal)
        if err.max() > self.verify_tolerance:
            j = int(np.argmax(err))
            raise _Fail(f"arm at {state.q[j]:.3f} rad on {self.robot.joint_names[j]}, "
                        f"{err[j]:.3f} rad from the planned {q_goal[j]:.3f}", state)
        if getattr(self.out.gripper, "width", None) is not None:
            try:  # the object may have slipped out on the way up
                self.out.gripper = self.driver.read_gripper()
            except BusError as exc:
                raise self.gripper_failed("after the lift: ", exc) from None
            self.check_held("after the lift")
        return state


def holds_object(gap: float, planned: float) -> bool:
    """Whether fingers measured ``gap`` (m) apart hold an object the grasp closes across
    ``planned`` m of: wider than :data:`EMPTY_GAP` and :data:`HOLD_FRACTION` of it."""
    return gap > max(EMPTY_GAP, HOLD_FRACTION * planned)


def planned_grip_width(record) -> float:
    """Width (m) of the picked object's box along the closing direction (tool y) of the grasp
    the trajectory goes to (``record``: a pick's record or report)."""
    grasp = (record.plan, *record.plan.alternatives)[record.grasp_index]
    obj = record.scene.objects[record.object_index]
    return HeldObject.from_grasp(grasp.grasp_pose, obj).grip_width


def _stop_of(rep):
    """The stop after a failed execution, as a StopReport."""
    unconfirmed = tuple(getattr(rep, "stop_unconfirmed", ()))
    servos = tuple(getattr(rep, "servos", ()))
    confirmed = tuple(s.id for s in servos if s.id not in unconfirmed)
    action = StopAction(rep.stop_action) if rep.stop_action else StopAction.NONE
    return StopReport(action, confirmed, unconfirmed, servos)


def _measured(driver):
    """The arm's state as read now, or None when it does not answer."""
    try:
        return driver.read_state()
    except BusError:
        return None


def _fingers_not_closing(driver, before, after) -> str:
    """Why the fingers read back after the close did not close ('' when they did): each
    must have moved FINGER_TRAVEL toward the closed angle, or reached it (or passed it: an
    object between the fingers can push one past it)."""
    if before is None or after is None:
        return "the driver did not read the fingers back"
    g = driver.servo_map.gripper
    closed, side = g.closed_rad, math.copysign(1.0, g.open_rad - g.closed_rad)
    stuck = [sid for sid, a in after.angle.items()
             if (a - closed) * side > FINGER_TRAVEL
             and abs(before.angle.get(sid, a) - closed) - abs(a - closed) < FINGER_TRAVEL]
    if not after.ok or stuck:
        bad = [f"ID {s.id} {s.health.value}" for s in after.servos
               if s.health is not ServoHealth.OK]
        bad += [f"ID {sid} at {after.angle[sid]:.3f} rad, not closing toward {closed:.3f} rad"
                for sid in stuck]
        return "the fingers did not close: " + ", ".join(bad)
    return ""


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


def _report(state: PickState, reason: str, run: _Run, record: _Record,
            settings: dict) -> PickReport:
    # every field of the record but the obstacles (the plan's settings name them)
    kept = {f.name: getattr(record, f.name) for f in fields(_Record) if f.name != "obstacles"}
    kept["executions"] = tuple(kept["executions"])
    return PickReport(state=state, reason=reason, stages=tuple(run.stages), settings=settings,
                      **kept)
