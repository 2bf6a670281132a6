"""The clearing's rounds: perceive, choose, pick, place, and the report of each object.

Base frame, metres, radians.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import Any

import numpy as np

from optgrasp.clear.evidence import Seen, bin_look, footprint_look
from optgrasp.clear.motions import (
    ArmFault,
    carry_motion,
    execute_segments,
    put_back_motion,
    return_motion,
    with_walls,
    withdraw_motion,
)
from optgrasp.collision.geometry import BoxObstacle, as_box
from optgrasp.collision.obstacles import Obstacles, box_obstacle, scene_obstacles
from optgrasp.errors import BusError, InvalidInput, NoTableFound
from optgrasp.grasp.gripper import JUSTINA_GRIPPER
from optgrasp.grasp.place import (
    HeldObject,
    PlacePlan,
    PlaceRegion,
    PlaceSettings,
    footprint_clearance,
    plan_place,
)
from optgrasp.hardware.servo_map import gripper_angle
from optgrasp.motion.settings import MotionSettings
from optgrasp.perception import PointCloud, perceive
from optgrasp.perception.table import over_table, robot_table_prior, table_box
from optgrasp.pipeline import (
    FINGER_TRAVEL,
    PickState,
    holds_object,
    pick,
    planned_grip_width,
)
from optgrasp.profile import profile_of

#: Justina's bin (base frame): 0.28 x 0.30 m, its floor 0.60 m up and its rim 0.10 m above,
#: at the robot's right hip, in front of the table's right corner and below its top;
#: objects are released 3 cm above the rim
JUSTINA_BIN = PlaceRegion((0.10, -0.60, 0.60), (0.28, 0.30), kind="bin", wall_height=0.10,
                          drop_height=0.03, name="bin")
#: place settings in a bin: objects may stand 1 cm apart (a table region keeps 2 cm), packed
#: against the walls and each other rather than spread
BIN_SETTINGS = PlaceSettings(margin=0.01, soft_clearance=0.0, pack=10.0)
#: a footprint gap (m) below which an object counts as obstructed by a neighbour
OBSTRUCTED = 0.05
#: two detections whose box centres are this close (m) are taken as the same object
SAME_OBJECT = 0.03


class ClearOutcome(StrEnum):
    """What happened to one object."""

    PLACED = "placed"                      # released in the region while held
    MISSED = "missed"                      # the grasp did not hold it: it was not carried
    DROPPED = "dropped"                    # held after the lift, lost before the release
    PICK_FAILED = "pick_failed"            # the pick ended in a failure state
    NO_PLACE = "no_place"                  # no place pose for it (it stays in the hand)
    CARRY_FAILED = "carry_failed"          # no collision-free motion to the place pose
    EXECUTION_FAILED = "execution_failed"  # the arm or the gripper failed on the way


class ClearState(StrEnum):
    """How the clearing ended."""

    EMPTY = "empty"            # the table holds no object
    STUCK = "stuck"            # objects are left that none of the tries could take
    NO_TABLE = "no_table"      # a cloud without a table
    ARM_FAILED = "arm_failed"  # the arm or the gripper failed: stopped
    HOLDING = "holding"        # an object could not be put down: it is still in the hand
    ROUNDS = "rounds"          # max_rounds used up


@dataclass(frozen=True, eq=False)
class ObjectReport:
    """One object tried: the round, where it stood (box centre, extents, box ``frame``; base
    frame), the outcome and why, the pick's report and the place plan (None when not
    reached), the last motion run after the pick (the carry, the put-back or the way home);
    ``put_back``: an object that could not be put down in the bin was set down again where
    it was picked; ``evidence``: what the robot saw of the object after the pick (the
    fingers' measured gap, looks at where it stood and into the bin), in order;
    ``held_until_release``: the measured gap showed it in the hand until the release;
    ``fault``: the arm or the gripper failed after the release (the clearing stops)."""

    round: int
    centre: np.ndarray
    extents: np.ndarray
    outcome: ClearOutcome
    reason: str
    pick: Any = field(default=None, repr=False)
    place: PlacePlan | None = field(default=None, repr=False)
    carry: Any = field(default=None, repr=False)
    time_s: float = 0.0
    put_back: bool = False
    frame: np.ndarray | None = field(default=None, repr=False)
    evidence: tuple[str, ...] = ()
    held_until_release: bool = False
    fault: str = ""

    @property
    def placed(self) -> bool:
        return self.outcome is ClearOutcome.PLACED


@dataclass(frozen=True, eq=False)
class ClearReport:
    """Outcome of :func:`clear_table`: the final state and why, every object tried in order,
    how many objects the last perception saw, the final scene and the rounds run."""

    state: ClearState
    reason: str
    objects: tuple[ObjectReport, ...]
    remaining: int
    scene: Any = None
    rounds: int = 0
    time_s: float = 0.0

    @property
    def success(self) -> bool:
        return self.state is ClearState.EMPTY

    @property
    def placed(self) -> int:
        return sum(o.placed for o in self.objects)


def pick_order(scene, reference=None, skip=(), among=None) -> list[int]:
    """Indices of ``scene``'s objects (base frame; only those of ``among`` when given) in
    the order to try them: objects nothing stands on, the tops of stacks first, then the
    least obstructed (largest footprint gap to a neighbour, up to :data:`OBSTRUCTED`), then
    the nearest to ``reference`` (x, y; default the origin); an object another stands on
    after those. Objects near a centre of ``skip`` (box centres that failed before) come
    last."""
    objs = scene.objects
    pool = range(len(objs)) if among is None else among
    ref = np.zeros(2) if reference is None else np.asarray(reference, float)[:2]
    below = {objs[i].supported_by for i in pool if objs[i].supported_by is not None}
    keys = []
    for i in pool:
        o = objs[i]
        # the neighbours, without the object it stands on and those standing on it
        others = [as_box(objs[j]) for j in pool
                  if j != i and j != o.supported_by and objs[j].supported_by != i]
        gap = footprint_clearance(o.frame, o.extents, others) if others else np.inf
        failed = any(np.linalg.norm(o.box_centre - np.asarray(s)) < SAME_OBJECT for s in skip)
        keys.append((failed, i in below, o.supported_by is None, -min(gap, OBSTRUCTED),
                     float(np.hypot(*(o.box_centre[:2] - ref))), i))
    return [k[-1] for k in sorted(keys)]


def clear_table(robot, cloud_source: Callable[[], Any], driver, bin_region: PlaceRegion, *,
                T_base_camera=None, on_picked: Callable[[np.ndarray], None] | None = None,
                on_put_back: Callable[[], None] | None = None,
                on_round: Callable[[int], None] | None = None,
                max_rounds: int = 20, rate_hz: float = 100.0,
                place_settings: PlaceSettings | None = None, motion_settings=None,
                pick_options: dict | None = None) -> ClearReport:
    """Clear the table seen in ``cloud_source()`` (a new cloud of the table as it is now, in
    the base frame, or the camera's with ``T_base_camera``) into ``bin_region`` with
    ``driver`` (a connected arm driver: the servo chain, the MuJoCo arm).

    Each round perceives a new cloud, takes the first object of :func:`pick_order` that has
    not failed since the last object was placed (a placed neighbour may free it), calls
    ``on_round(round)`` (1, 2, ...), picks it with :func:`~optgrasp.pipeline.pick`
    (``pick_options`` are passed on), calls ``on_picked(grasp_pose)`` (4x4, base frame: e.g.
    a synthetic world taking the object off its table), checks that it is held (below),
    plans the place, carries the object there, releases it, withdraws and goes back to where
    the arm stood when clearing began (so that every pick starts from there). It ends when
    the table is empty, when every object left has failed, when the arm fails or an object
    could neither be put in the bin nor back where it was picked (it is still in the hand;
    ``on_put_back()`` is called after it was put back), or after ``max_rounds`` rounds.

    Each report says what the robot's own evidence shows (:attr:`ObjectReport.evidence`):
    where the driver measures the fingers' gap, a pick whose fingers hold nothing at the
    close or after the lift is MISSED and one that loses the object on the way DROPPED; a
    look after the lift (a new cloud) at the object's footprint that shows it still standing
    there makes it MISSED too (the arm in the way makes that look unknown, and the carry goes
    on); a look into the bin after the release shows whether something arrived there. An
    object MISSED is not carried: the arm goes back home and the clearing goes on, as after
    a pick whose fingers were blocked at the close while the arm answers (twice in a row
    ends it: the gripper may be at fault). An object found again where it was picked, in
    the next round, was not held either: its report becomes MISSED."""
    options, fixtures = _clear_options(driver, bin_region, max_rounds, pick_options)
    t0 = time.perf_counter()
    reports: list[ObjectReport] = []
    failed: list[np.ndarray] = []
    in_bin: list[BoxObstacle] = []
    q_home, why = _start_position(robot, driver)   # every pick starts where the first does
    if q_home is None:
        return ClearReport(ClearState.ARM_FAILED, why, (), -1)
    rounds = _Rounds(robot, lambda: _new_cloud(cloud_source, T_base_camera), driver,
                     bin_region, fixtures, on_picked, rate_hz, place_settings, motion_settings,
                     options, q_home)

    def done(state: ClearState, reason: str, scene=None, left: int = -1) -> ClearReport:
        return ClearReport(state, reason, tuple(reports), left, scene, len(reports),
                           time.perf_counter() - t0)

    cloud, blocked = None, 0
    while True:
        cloud, scene = _look(robot, rounds.cloud_source() if cloud is None else cloud)
        if scene is None:
            return done(ClearState.NO_TABLE, cloud)
        on = on_table(scene, cloud)
        _recheck_last(reports, in_bin, failed, scene, on)
        if not on:
            return done(ClearState.EMPTY, "the table is empty", scene, 0)
        if len(reports) >= max_rounds:
            return done(ClearState.ROUNDS, f"{max_rounds} rounds used up", scene, len(on))
        k = pick_order(scene, robot.arm_origin, failed, on)[0]
        obj = scene.objects[k]
        if any(np.linalg.norm(obj.box_centre - f) < SAME_OBJECT for f in failed):
            return done(ClearState.STUCK, f"{len(on)} object(s) left that could not be "
                        "taken", scene, len(on))
        if on_round is not None:
            on_round(len(reports) + 1)
        rep, cloud = rounds.clear_one(cloud, k, in_bin, len(reports) + 1)
        reports.append(rep)
        blocked = blocked + 1 if _blocked(rep) else 0
        if rep.placed:
            in_bin.append(BoxObstacle(rep.place.rest_pose, np.asarray(obj.extents, float)))
            failed.clear()  # the table changed: what a neighbour blocked may be free now
        stop = _stop_after(rep, blocked)
        if stop is not None:
            return done(*stop, scene, len(on) - rep.placed)
        if not rep.placed:
            if rep.put_back and on_put_back is not None:
                on_put_back()
            failed.append(np.asarray(obj.box_centre, float))


def _start_position(robot, driver) -> tuple[np.ndarray | None, str]:
    """Where the arm stands (rad, within its limits), or None and why it could not be read."""
    try:
        return np.clip(robot.check_q(driver.read_state().q, "the arm's start position"),
                       robot.lower, robot.upper), ""
    except BusError as exc:
        return None, f"reading the arm's start position: {exc}"


def _recheck_last(reports: list, in_bin: list, failed: list, scene, on) -> None:
    """The last report, placed without the fingers showing it held until the release, made
    MISSED when ``scene`` shows it still where it was picked (:func:`_still_there`)."""
    last = reports[-1] if reports else None
    if last is not None and last.placed and not last.held_until_release and \
            _still_there(last, scene, on):
        reports[-1] = replace(last, outcome=ClearOutcome.MISSED, reason=(
            "the object is still on the table where it was picked: the grasp did not hold it"))
        in_bin.pop()
        failed.append(last.centre)


def _stop_after(rep: ObjectReport, blocked: int) -> tuple[ClearState, str] | None:
    """Why the clearing ends after ``rep`` (``blocked``: picks in a row whose fingers were
    blocked), or None."""
    if rep.fault:
        return ClearState.ARM_FAILED, rep.fault
    if rep.placed:
        return None
    if rep.outcome is ClearOutcome.EXECUTION_FAILED:
        return ClearState.ARM_FAILED, rep.reason
    if blocked >= 2:
        return ClearState.ARM_FAILED, ("the fingers were blocked at the close on two objects "
                                       "in a row: the gripper may be at fault")
    if rep.outcome in (ClearOutcome.NO_PLACE, ClearOutcome.CARRY_FAILED) and not rep.put_back:
        return ClearState.HOLDING, rep.reason
    return None


def _clear_options(driver, bin_region, max_rounds, pick_options) -> tuple[dict, tuple]:
    """The checked pick options, the bin's walls among their fixtures, and the fixtures
    given (InvalidInput naming a bad argument)."""
    if not isinstance(bin_region, PlaceRegion):
        raise InvalidInput(f"bin_region must be a PlaceRegion, got {type(bin_region).__name__}")
    if driver is None:
        raise InvalidInput("clear_table needs a driver: the objects are moved, not only planned")
    if isinstance(max_rounds, bool) or not isinstance(max_rounds, int) or max_rounds < 1:
        raise InvalidInput(f"max_rounds must be an integer >= 1, got {max_rounds!r}")
    options = dict(pick_options or {})
    for bad in ("driver", "select", "T_base_camera", "rate_hz"):
        if bad in options:
            raise InvalidInput(f"pick_options must not set {bad!r}: clear_table sets it")
    # the bin is a known fixture: the picks and the carries keep clear of its walls
    fixtures = tuple(options.get("fixtures", ()))
    options["fixtures"] = (*fixtures, *bin_region.walls())
    return options, fixtures


#: an object of a new scene that covers this fraction of a picked object's footprint (or
#: whose own footprint it covers), and the grasp point, stands where that one stood
SAME_PLACE = 0.5


def _still_there(rep: ObjectReport, scene, on) -> bool:
    """Whether an object of ``scene`` on the table (indices ``on``) stands where ``rep``'s
    object was picked: its footprint holds the point the fingers closed on (within
    :data:`SAME_OBJECT`), its top rises above the picked one's bottom by half the lower of
    their heights (the object the picked one stood on does not) and it overlaps the picked
    one's footprint by :data:`SAME_PLACE` of either (a moved or differently perceived object
    still covers most of the spot; a neighbour perceived as part of the picked object's box
    does not hold the grasp point)."""
    pick = rep.pick
    if rep.frame is None or pick is None or pick.plan is None or pick.grasp_index is None:
        return False
    grasp = (pick.plan, *pick.plan.alternatives)[pick.grasp_index]
    point = np.eye(4)
    point[:3, 3] = np.asarray(grasp.grasp_pose, float)[:3, 3]
    dot = np.full(3, 2 * SAME_OBJECT)
    bottom = rep.centre[2] - 0.5 * rep.extents[2]
    return any(_covered(point, dot, o.frame, o.extents) > 0.0
               # standing where it stood, not below it (the object it was stacked on)
               and o.box_centre[2] + 0.5 * o.extents[2] > bottom + 0.5 * min(rep.extents[2],
                                                                             o.extents[2])
               and max(_covered(rep.frame, rep.extents, o.frame, o.extents),
                       _covered(o.frame, o.extents, rep.frame, rep.extents)) >= SAME_PLACE
               for o in (scene.objects[i] for i in on))


def _covered(frame_a, extents_a, frame_b, extents_b, step: float = 0.005) -> float:
    """Fraction of box a's footprint (a grid of points ``step`` m apart) inside box b's."""
    ha = 0.5 * np.asarray(extents_a, float)[:2]
    n = np.maximum(np.ceil(2 * ha / step).astype(int), 1)
    u, v = (np.linspace(-h, h, k) for h, k in zip(ha, n, strict=True))
    uu, vv = np.meshgrid(u, v)
    fa, fb = np.asarray(frame_a, float), np.asarray(frame_b, float)
    pts = fa[:3, 3] + uu.reshape(-1, 1) * fa[:3, 0] + vv.reshape(-1, 1) * fa[:3, 1]
    local = (pts - fb[:3, 3]) @ fb[:3, :2]
    return float(np.mean(np.all(np.abs(local) <= 0.5 * np.asarray(extents_b, float)[:2],
                                axis=1)))


def on_table(scene, cloud) -> list[int]:
    """Indices of ``scene``'s objects (base frame) that stand on the table: their box
    centre over the table top's rectangle (:func:`~optgrasp.perception.table.table_box`
    of the plane's inliers in ``cloud``). What stands above the plane's height beside the
    table (the objects in a bin at its side) is not on it."""
    if not scene.objects:
        return []
    centres = np.array([o.box_centre for o in scene.objects], float)
    return [int(i) for i in np.flatnonzero(over_table(scene.plane, cloud, centres))]


def _new_cloud(cloud_source, T_base_camera) -> PointCloud:
    """A new cloud from ``cloud_source()``, in the base frame."""
    cloud = cloud_source()
    if not isinstance(cloud, PointCloud):
        raise InvalidInput(f"cloud_source must return a PointCloud, got {type(cloud).__name__}")
    if cloud.frame != "base":
        if T_base_camera is None:
            raise InvalidInput(f"the cloud is in the {cloud.frame!r} frame: pass T_base_camera")
        cloud = cloud.transform(T_base_camera)
    return cloud


def _look(robot, cloud):
    """``cloud`` (base frame) and its scene; (reason, None) without a table."""
    try:
        return cloud, perceive(cloud, table_prior=robot_table_prior(robot))
    except NoTableFound as exc:
        return str(exc), None


def _blocked(rep: ObjectReport) -> bool:
    """Whether ``rep``'s pick failed because its fingers did not close."""
    return rep.pick is not None and rep.pick.state is PickState.GRIPPER_FAILED and \
        rep.outcome is ClearOutcome.PICK_FAILED


#: the reason of an object the fingers held until they let it go
_HELD = "held until the release"
#: the carry's segments that end above the place's spot, or at it
_OVER_THE_SPOT = ("across", "carry", "place")
#: pick states after which the arm is still fine and another object may be tried
_PLANNING_FAILURES = (PickState.NO_OBJECT, PickState.UNREACHABLE, PickState.TRAJECTORY_INVALID)


#: the carry's limits as fractions of the pick's (velocity, acceleration, jerk): in the
#: MuJoCo clutter trial (scenes 0, 3 and 8) at the pick's own limits 5 of the objects held
#: after the lift slipped out of the fingers on the way to the bin, at these none did
CARRY_SCALE = (0.5, 1.0 / 3.0, 1.0 / 3.0)


def carry_settings(motion: MotionSettings) -> MotionSettings:
    """``motion`` with the limits of a motion with the object in the hand: velocity,
    acceleration and jerk scaled by :data:`CARRY_SCALE`."""
    lim = motion.limits
    v, a, j = CARRY_SCALE
    return replace(motion, limits=replace(
        lim, velocity_scale=lim.velocity_scale * v,
        acceleration=_scaled(lim.acceleration, a), jerk=_scaled(lim.jerk, j)))


def _scaled(value, factor: float):
    """A limit (a number or one per joint) times ``factor``."""
    return value * factor if isinstance(value, float) else tuple(x * factor for x in value)


class _Rounds:
    """What every round of a clearing shares, and one round: :meth:`clear_one`."""

    def __init__(self, robot, cloud_source, driver, region: PlaceRegion, fixtures, on_picked,
                 rate_hz: float, place_settings, motion_settings, options: dict,
                 q_home) -> None:
        self.robot, self.cloud_source, self.driver, self.region = robot, cloud_source, \
            driver, region
        self.fixtures, self.on_picked, self.rate_hz = fixtures, on_picked, rate_hz
        if place_settings is None:
            place_settings = BIN_SETTINGS if region.kind == "bin" else PlaceSettings()
        self.place_settings, self.options, self.q_home = place_settings, options, q_home
        self.motion = MotionSettings() if motion_settings is None else motion_settings
        self.carrying = carry_settings(self.motion)
        self.q_ready = profile_of(robot).ready

    def clear_one(self, cloud, k: int, in_bin, round_: int):
        """Pick object ``k`` of ``cloud``'s scene, put it in the region and go home: its
        report, and the cloud of the last look when it shows the table as the next round
        finds it (else None)."""
        t0 = time.perf_counter()
        # the objects already in the bin are known boxes, as its walls: the pick's ways (a
        # searched route may pass over the bin) keep clear of them too
        options = {**self.options, "fixtures": (*self.options.get("fixtures", ()), *in_bin)}
        r = pick(self.robot, cloud, driver=self.driver, select=k, rate_hz=self.rate_hz,
                 motion_settings=self.motion, **options)
        obj = r.scene.objects[k] if r.scene is not None else None
        nan = np.full(3, np.nan)
        base = ObjectReport(round_, np.asarray(nan if obj is None else obj.box_centre, float),
                            np.asarray(nan if obj is None else obj.extents, float),
                            ClearOutcome.PICK_FAILED, "", r,
                            frame=None if obj is None else np.asarray(obj.frame, float))

        def report(outcome, reason, place=None, carry=None, evidence=(), **more):
            return replace(base, outcome=outcome, reason=reason, place=place, carry=carry,
                           evidence=tuple(evidence), time_s=time.perf_counter() - t0, **more)

        if not r.success:
            return self.failed_pick(r, report, in_bin), None
        grasp = (r.plan, *r.plan.alternatives)[r.grasp_index]
        if self.on_picked is not None:
            self.on_picked(np.array(grasp.grasp_pose))
        held = HeldObject.from_grasp(grasp.grasp_pose, obj, name=f"object {k}")
        opening = (self.options.get("gripper") or JUSTINA_GRIPPER).max_opening
        if held.grip_width > opening:  # a planner that does not check the opening (thesis)
            return report(ClearOutcome.NO_PLACE, f"the grasp closed across "
                          f"{held.grip_width * 1e3:.0f} mm of the object, wider than the "
                          f"{opening * 1e3:.0f} mm opening: it is not held as planned"), None
        evidence, verdict = self.held_after_lift(r, obj)
        table = table_box(r.scene.plane, r.cloud)
        obstacles = _carry_obstacles(r, obj, in_bin, self.fixtures, self.options)
        if verdict is False:
            back = return_motion(self.robot, self.q_now(), self.q_home, table,
                                 self.with_bin(obstacles), as_box(obj), self.q_ready,
                                 self.motion)
            return self.go_back(report, f"not held after the lift: {evidence[-1]}", back,
                                evidence), None
        return self.place_held(r, k, obj, held, in_bin, (table, obstacles), report, evidence)

    def with_bin(self, obstacles: Obstacles) -> Obstacles:
        """``obstacles`` and the bin's walls (the ways home without an object are not
        checked by :func:`~optgrasp.clear.motions.walls_hit`)."""
        return with_walls(obstacles, self.region)

    def q_now(self):
        """Where the arm is now (rad; a joint at its limit can read a hair beyond it)."""
        return np.clip(np.asarray(self.driver.read_state().q, float), self.robot.lower,
                       self.robot.upper)

    def place_held(self, r, k, obj, held, in_bin, scene, report, evidence):
        """Plan the place of the object in the hand, carry it there, release it, go home."""
        table, obstacles = scene
        try:  # where the arm is now: it may have settled since the pick's last reading
            q_now = self.q_now()
        except BusError as exc:
            return report(ClearOutcome.EXECUTION_FAILED, f"reading the arm after the pick: "
                          f"{exc}", evidence=evidence), None
        place = plan_place(self.robot, held, r.scene, self.region, exclude=k,
                           obstacles=tuple(in_bin), table=table, q_current=q_now,
                           settings=self.place_settings)

        def give_up(outcome, reason, traj=None):
            """Set the object down where it was picked, when that motion is clear."""
            back = put_back_motion(self.robot, q_now, r.trajectory, held, table, obstacles,
                                   self.carrying, self.q_home)
            if not back.success:
                return report(outcome, f"{reason}; not put back: {back.message}", place,
                              traj, evidence)
            try:
                execute_segments(self.driver, self.robot, back, self.rate_hz)
            except ArmFault as exc:
                return report(ClearOutcome.EXECUTION_FAILED, f"{reason}; putting it back: "
                              f"{exc}", place, traj, evidence)
            return report(outcome, f"{reason}; put back where it was picked", place, back,
                          evidence, put_back=True)

        if not place.success:
            return give_up(ClearOutcome.NO_PLACE, f"place {place.status.value}: "
                           f"{place.reason}"), None
        traj = carry_motion(self.robot, q_now, place, held, table, self.carrying,
                            self.q_home, self.q_ready, obstacles)
        if not traj.success:
            return give_up(ClearOutcome.CARRY_FAILED, f"carry {traj.status}: "
                           f"{traj.message}", traj), None
        fault = ""
        try:
            readings = execute_segments(self.driver, self.robot, traj, self.rate_hz,
                                        watch=getattr(r.gripper, "width", None) is not None)
        except ArmFault as exc:
            if not exc.released:
                return report(ClearOutcome.EXECUTION_FAILED, str(exc), place, traj,
                              evidence), None
            readings, fault = exc.readings, str(exc)  # it was let go before the fault
        outcome, why, seen, cloud = self.after_release(r, obj, readings, place)
        return report(outcome, why + (f"; then the arm failed: {fault}" if fault else ""),
                      place, traj, (*evidence, *seen), fault=fault,
                      held_until_release=bool(seen) and seen[0].startswith(_HELD)), \
            None if fault else cloud

    def held_after_lift(self, r, obj) -> tuple[list[str], bool | None]:
        """What shows whether the lifted object is in the hand: the fingers' measured gap
        (decides when there is one) and a look at where it stood; True, False, or None
        when nothing tells."""
        out = []
        gap = getattr(r.gripper, "width", None)
        if gap is not None:  # the pick's verify found it wide enough to hold the object
            out.append(f"after the lift the fingers are {gap * 1e3:.0f} mm apart, the grasp "
                       f"closes across {planned_grip_width(r) * 1e3:.0f} mm")
        look = footprint_look(self.cloud_source(), r.scene.plane, obj)
        out.append(f"the look where it stood: {look.seen.value} ({look.describe()})")
        if gap is not None:
            return out, True
        return out, {Seen.OCCUPIED: False, Seen.VACANT: True}.get(look.seen)

    def after_release(self, r, obj, readings, place):
        """The outcome of a carry that ran: (outcome, reason, evidence, the look's cloud)
        from the fingers read back on the way (``readings``: (segment, GripperState)) and a
        look into the bin around the place's spot."""
        planned = planned_grip_width(r)
        widths = [(name, st.width) for name, st in readings if st.width is not None]
        lost = next(((n, w) for n, w in widths if not holds_object(w, planned)), None)
        cloud = self.cloud_source()
        look = bin_look(r.cloud, cloud, self.region, obj.extents,
                        spot=place.object_pose[:3, 3]) if self.region.kind == "bin" else None
        seen = [] if look is None else [f"the look into {self.region.name} around the spot: "
                                        f"{look.seen.value} ({look.describe()})"]
        region = self.region.name
        if lost is None and widths:
            why = f"{_HELD} (the fingers {widths[-1][1] * 1e3:.0f} mm apart before it)"
            # the fingers decide: in the MuJoCo trial the look into the bin around the spot
            # saw nothing new after 4 releases of objects held until then, and all 4 had
            # landed in the bin
            return ClearOutcome.PLACED, f"placed in {region}: {why}", [why, *seen], cloud
        if lost is not None:
            where = (f"after segment {lost[0]!r} the fingers are {lost[1] * 1e3:.0f} mm apart, "
                     f"the grasp closes across {planned * 1e3:.0f} mm")
            # lost on the way down from the pre-place above its spot, and seen arriving there
            if lost[0] in _OVER_THE_SPOT and look is not None and look.seen is Seen.OCCUPIED:
                return ClearOutcome.PLACED, (f"placed in {region}: lost above it ({where}), "
                                             "and seen arriving"), [where, *seen], cloud
            return ClearOutcome.DROPPED, f"dropped on the way: {where}", [where, *seen], cloud
        if look is not None and look.seen is Seen.VACANT:
            return ClearOutcome.DROPPED, (f"not in {region}: the look into it shows nothing "
                                          "new around the spot"), seen, cloud
        return ClearOutcome.PLACED, f"placed in {region}", seen, cloud

    def failed_pick(self, r, report, in_bin) -> ObjectReport:
        """The report of a pick that failed; after one that held nothing, or whose fingers
        were blocked at the close while the arm answers, the arm goes home first, clear of
        the table, its objects, ``in_bin`` (boxes) and the bin's walls."""
        why = f"pick {r.state.value}: {r.reason}"
        if r.state in _PLANNING_FAILURES:
            return report(ClearOutcome.PICK_FAILED, why)
        at_close = r.stages[-1].stage is PickState.CLOSE_GRIPPER
        if r.state is PickState.NOT_HELD or (r.state is PickState.GRIPPER_FAILED and at_close
                                             and self.arm_fine(r)):
            obstacles = self.with_bin(_carry_obstacles(r, r.scene.objects[r.object_index],
                                                       in_bin, self.fixtures, self.options))
            table = table_box(r.scene.plane, r.cloud)
            try:
                q = self.q_now()
            except BusError as exc:
                return report(ClearOutcome.EXECUTION_FAILED, f"{why}; reading the arm: {exc}")
            back = withdraw_motion(self.robot, q, r.trajectory, table, obstacles, self.motion,
                                   self.q_home) if at_close else \
                return_motion(self.robot, q, self.q_home, table, obstacles,
                              as_box(r.scene.objects[r.object_index]), self.q_ready,
                              self.motion)
            if r.state is PickState.NOT_HELD:
                return self.go_back(report, why, back)
            return self.reopened(report, why, back)
        return report(ClearOutcome.EXECUTION_FAILED, why)

    @staticmethod
    def arm_fine(r) -> bool:
        """Whether only the fingers failed: the arm answered after the failure, held where
        it stood, and every finger servo reads back healthy."""
        stop = r.stop
        return r.arm_state is not None and r.gripper is not None and r.gripper.ok and \
            stop is not None and not isinstance(stop, str) and not stop.unconfirmed

    def go_back(self, report, why: str, back, evidence=()) -> ObjectReport:
        """MISSED: ``why``; the arm takes ``back`` home when it can."""
        if not back.success:
            return report(ClearOutcome.MISSED, f"{why}; the arm stays where it is: no way "
                          f"home ({back.message})", carry=back, evidence=evidence)
        try:
            execute_segments(self.driver, self.robot, back, self.rate_hz)
        except ArmFault as exc:
            return report(ClearOutcome.EXECUTION_FAILED, f"{why}; going home: {exc}",
                          carry=back, evidence=evidence)
        return report(ClearOutcome.MISSED, f"{why}; the arm went home", carry=back,
                      evidence=evidence)

    def reopened(self, report, why: str, back) -> ObjectReport:
        """After fingers blocked at the close: reopen them and withdraw along ``back``; a
        pick failure when they opened again (they were blocked by something), an execution
        failure when they did not or the way out fails."""
        if not back.success:
            return report(ClearOutcome.EXECUTION_FAILED, f"{why}; no way out of the grasp: "
                          f"{back.message}", carry=back)
        try:
            execute_segments(self.driver, self.robot, back, self.rate_hz)
            fingers = self.driver.read_gripper()
        except (ArmFault, BusError) as exc:
            return report(ClearOutcome.EXECUTION_FAILED, f"{why}; withdrawing: {exc}",
                          carry=back)
        stuck = _not_open(self.driver, fingers, self.motion.open_width)
        if stuck:
            return report(ClearOutcome.EXECUTION_FAILED, f"{why}; after the withdrawal "
                          f"{stuck}: the gripper is at fault", carry=back)
        return report(ClearOutcome.PICK_FAILED, f"{why}; the arm answers and the fingers "
                      "opened again: they were blocked, the arm withdrew", carry=back)


def _not_open(driver, fingers, width: float) -> str:
    """Why ``fingers`` (read back after an open to ``width``, m) are not open ('' when
    they are): a measured gap 1 cm short of it, or a finger more than FINGER_TRAVEL from the
    map's angle of that width."""
    if not fingers.ok:
        return "the finger servos do not read back healthy"
    if fingers.width is not None:
        short = fingers.width < width - 0.01
        return f"the fingers are only {fingers.width * 1e3:.0f} mm apart" if short else ""
    goal = gripper_angle(driver.servo_map.gripper, width)
    far = [f"ID {sid} at {a:.3f} rad" for sid, a in fingers.angle.items()
           if abs(a - goal) > FINGER_TRAVEL]
    return f"{', '.join(far)}, not at the open {goal:.3f} rad" if far else ""


def _carry_obstacles(r, obj, in_bin, fixtures, options: dict) -> Obstacles:
    """What the carry keeps clear of: the objects left on the table and the unexplained
    points of the pick's cloud (unless the pick was blind to them: ``avoid_obstacles``
    False), the objects already in the bin and the ``fixtures`` (boxes; base frame). The
    bin's walls are checked by :func:`walls_hit`."""
    table_side = (scene_obstacles(r.scene, r.cloud, obj).items
                  if options.get("avoid_obstacles", True) else ())
    return Obstacles([*table_side,
                      *[box_obstacle(b, name=f"object {i + 1} in the bin")
                        for i, b in enumerate(in_bin)],
                      *[box_obstacle(b, name=f"fixture {i + 1}")
                        for i, b in enumerate(fixtures)]])


