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

from optgrasp.clear.motions import (
    ArmFault,
    carry_motion,
    execute_segments,
    put_back_motion,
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
from optgrasp.perception import PointCloud, perceive
from optgrasp.perception.table import over_table, robot_table_prior, table_box
from optgrasp.pipeline import PickState, pick
from optgrasp.profile import profile_of

#: Justina's bin (base frame): 0.28 x 0.30 m, its floor 0.60 m up and its rim 0.10 m above,
#: at the robot's right hip, in front of the table's right corner and below its top;
#: objects are released 3 cm above the rim
JUSTINA_BIN = PlaceRegion((0.10, -0.60, 0.60), (0.28, 0.30), kind="bin", wall_height=0.10,
                          drop_height=0.03, name="bin")
#: place settings in a bin: objects may stand 1 cm apart (a table region keeps 2 cm), packed
#: against the walls and each other rather than spread
BIN_SETTINGS = PlaceSettings(margin=0.01, soft_clearance=0.0, pack=1.0)
#: a footprint gap (m) below which an object counts as obstructed by a neighbour
OBSTRUCTED = 0.05
#: two detections whose box centres are this close (m) are taken as the same object
SAME_OBJECT = 0.03


class ClearOutcome(StrEnum):
    """What happened to one object."""

    PLACED = "placed"
    MISSED = "missed"                      # the pick and the carry ran, but the object stayed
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
    """One object tried: the round, where it stood (box centre, extents; base frame), the
    outcome and why, the pick's report and the place plan (None when not reached);
    ``put_back``: an object that could not be put down in the bin was set down again where
    it was picked."""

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
                max_rounds: int = 20, rate_hz: float = 100.0,
                place_settings: PlaceSettings | None = None, motion_settings=None,
                pick_options: dict | None = None) -> ClearReport:
    """Clear the table seen in ``cloud_source()`` (a new cloud of the table as it is now, in
    the base frame, or the camera's with ``T_base_camera``) into ``bin_region`` with
    ``driver`` (a connected arm driver: the servo chain, the MuJoCo arm).

    Each round perceives a new cloud, takes the first object of :func:`pick_order` that has
    not failed since the last object was placed (a placed neighbour may free it), picks it
    with :func:`~optgrasp.pipeline.pick` (``pick_options`` are
    passed on), calls ``on_picked(grasp_pose)`` (4x4, base frame: e.g. a synthetic world
    taking the object off its table), plans the place, carries the object there, releases
    it, withdraws and goes back to where the arm stood when clearing began (so that every
    pick starts from there). It ends when the table is empty, when every object left has
    failed, when the arm fails or an object could neither be put in the bin nor back where it
    was picked (it is still in the hand; ``on_put_back()`` is called after it was put back),
    or after ``max_rounds`` rounds. An object found again where it was picked, after its
    carry, was not held: its report says MISSED."""
    options, fixtures = _clear_options(driver, bin_region, max_rounds, pick_options)
    t0 = time.perf_counter()
    reports: list[ObjectReport] = []
    failed: list[np.ndarray] = []
    in_bin: list[BoxObstacle] = []
    ref = robot.arm_origin
    try:  # every pick starts where the first one does
        q_home = np.clip(robot.check_q(driver.read_state().q, "the arm's start position"),
                         robot.lower, robot.upper)
    except BusError as exc:
        return ClearReport(ClearState.ARM_FAILED, f"reading the arm's start position: {exc}",
                           (), -1)

    def done(state: ClearState, reason: str, scene=None, left: int = -1) -> ClearReport:
        return ClearReport(state, reason, tuple(reports), left, scene, len(reports),
                           time.perf_counter() - t0)

    while True:
        cloud, scene = _look(robot, cloud_source, T_base_camera)
        if scene is None:
            return done(ClearState.NO_TABLE, cloud)
        on = on_table(scene, cloud)
        if reports and reports[-1].placed and _still_there(reports[-1], scene, on):
            reports[-1] = replace(reports[-1], outcome=ClearOutcome.MISSED, reason=(
                "the object is still on the table where it was picked: the grasp did not "
                "hold it"))
            in_bin.pop()
            failed.append(reports[-1].centre)
        if not on:
            return done(ClearState.EMPTY, "the table is empty", scene, 0)
        if len(reports) >= max_rounds:
            return done(ClearState.ROUNDS, f"{max_rounds} rounds used up", scene, len(on))
        k = pick_order(scene, ref, failed, on)[0]
        obj = scene.objects[k]
        if any(np.linalg.norm(obj.box_centre - f) < SAME_OBJECT for f in failed):
            return done(ClearState.STUCK, f"{len(on)} object(s) left that could not be "
                        "taken", scene, len(on))
        rep = _clear_one(robot, cloud, k, driver, bin_region, (in_bin, fixtures), on_picked,
                         rate_hz, place_settings, motion_settings, options, len(reports) + 1,
                         q_home)
        reports.append(rep)
        if rep.placed:
            in_bin.append(BoxObstacle(rep.place.rest_pose, np.asarray(obj.extents, float)))
            failed.clear()  # the table changed: what a neighbour blocked may be free now
        elif rep.outcome is ClearOutcome.EXECUTION_FAILED:
            return done(ClearState.ARM_FAILED, rep.reason, scene, len(on))
        elif rep.outcome in (ClearOutcome.NO_PLACE, ClearOutcome.CARRY_FAILED) and \
                not rep.put_back:
            return done(ClearState.HOLDING, rep.reason, scene, len(on))
        else:
            if rep.put_back and on_put_back is not None:
                on_put_back()
            failed.append(np.asarray(obj.box_centre, float))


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


def _still_there(rep: ObjectReport, scene, on) -> bool:
    """Whether an object of ``scene`` on the table (indices ``on``) stands where ``rep``'s
    object was picked: its box centre within :data:`SAME_OBJECT`, its extents alike."""
    return any(np.linalg.norm(scene.objects[i].box_centre - rep.centre) < SAME_OBJECT
               and np.all(np.abs(np.sort(scene.objects[i].extents) - np.sort(rep.extents))
                          < SAME_OBJECT) for i in on)


def on_table(scene, cloud) -> list[int]:
    """Indices of ``scene``'s objects (base frame) that stand on the table: their box
    centre over the table top's rectangle (:func:`~optgrasp.perception.table.table_box`
    of the plane's inliers in ``cloud``). What stands above the plane's height beside the
    table (the objects in a bin at its side) is not on it."""
    if not scene.objects:
        return []
    centres = np.array([o.box_centre for o in scene.objects], float)
    return [int(i) for i in np.flatnonzero(over_table(scene.plane, cloud, centres))]


def _look(robot, cloud_source, T_base_camera):
    """A new cloud (base frame) and its scene; (reason, None) without a table."""

    cloud = cloud_source()
    if not isinstance(cloud, PointCloud):
        raise InvalidInput(f"cloud_source must return a PointCloud, got {type(cloud).__name__}")
    if cloud.frame != "base":
        if T_base_camera is None:
            raise InvalidInput(f"the cloud is in the {cloud.frame!r} frame: pass T_base_camera")
        cloud = cloud.transform(T_base_camera)
    try:
        return cloud, perceive(cloud, table_prior=robot_table_prior(robot))
    except NoTableFound as exc:
        return str(exc), None


#: pick states after which the arm is still fine and another object may be tried
_PLANNING_FAILURES = (PickState.NO_OBJECT, PickState.UNREACHABLE, PickState.TRAJECTORY_INVALID)


def _clear_one(robot, cloud, k: int, driver, region: PlaceRegion, known, on_picked,
               rate_hz: float, place_settings, motion_settings, options: dict,
               round_: int, q_home) -> ObjectReport:
    """Pick object ``k`` of ``cloud``'s scene, put it on ``region`` and go to ``q_home``;
    ``known``: the boxes in the bin and the fixtures other than the bin (base frame)."""
    in_bin, fixtures = known
    t0 = time.perf_counter()
    r = pick(robot, cloud, driver=driver, select=k, rate_hz=rate_hz,
             motion_settings=motion_settings, **options)
    obj = r.scene.objects[k] if r.scene is not None else None
    centre = np.asarray(obj.box_centre if obj is not None else np.full(3, np.nan), float)
    extents = np.asarray(obj.extents if obj is not None else np.full(3, np.nan), float)

    def report(outcome, reason, place=None, carry=None) -> ObjectReport:
        return ObjectReport(round_, centre, extents, outcome, reason, r, place, carry,
                            time.perf_counter() - t0)

    if not r.success:
        outcome = ClearOutcome.PICK_FAILED if r.state in _PLANNING_FAILURES else \
            ClearOutcome.EXECUTION_FAILED
        return report(outcome, f"pick {r.state.value}: {r.reason}")
    grasp = (r.plan, *r.plan.alternatives)[r.grasp_index]
    if on_picked is not None:
        on_picked(np.array(grasp.grasp_pose))
    held = HeldObject.from_grasp(grasp.grasp_pose, obj, name=f"object {k}")
    opening = (options.get("gripper") or JUSTINA_GRIPPER).max_opening
    if held.grip_width > opening:  # a planner that does not check the opening (the thesis')
        return report(ClearOutcome.NO_PLACE, f"the grasp closed across "
                      f"{held.grip_width * 1e3:.0f} mm of the object, wider than the "
                      f"{opening * 1e3:.0f} mm opening: it is not held as planned")
    table = table_box(r.scene.plane, r.cloud)
    try:  # where the arm is now: it may have settled since the pick's last reading
        q_now = np.asarray(driver.read_state().q, float)
    except BusError as exc:
        return report(ClearOutcome.EXECUTION_FAILED, f"reading the arm after the pick: {exc}")
    # measured: a joint at its limit can read a hair beyond it
    q_now = np.clip(q_now, robot.lower, robot.upper)
    if place_settings is None:
        place_settings = BIN_SETTINGS if region.kind == "bin" else PlaceSettings()
    place = plan_place(robot, held, r.scene, region, exclude=k, obstacles=tuple(in_bin),
                       table=table, q_current=q_now, settings=place_settings)
    q_ready = profile_of(robot).ready
    obstacles = _carry_obstacles(r, obj, in_bin, fixtures, options)

    def give_up(outcome, reason, traj=None) -> ObjectReport:
        """Set the object down where it was picked, when that motion is clear."""
        back = put_back_motion(robot, q_now, r.trajectory, held, table, obstacles,
                               motion_settings, q_home)
        if back.success:
            try:
                execute_segments(driver, robot, back, rate_hz)
            except ArmFault as exc:
                return report(ClearOutcome.EXECUTION_FAILED, f"{reason}; putting it back: "
                              f"{exc}", place, traj)
            rep = report(outcome, f"{reason}; put back where it was picked", place, back)
            return replace(rep, put_back=True)
        return report(outcome, f"{reason}; not put back: {back.message}", place, traj)

    if not place.success:
        return give_up(ClearOutcome.NO_PLACE, f"place {place.status.value}: {place.reason}")
    traj = carry_motion(robot, q_now, place, held, table, motion_settings, q_home, q_ready,
                        obstacles)
    if not traj.success:
        return give_up(ClearOutcome.CARRY_FAILED, f"carry {traj.status}: {traj.message}", traj)
    try:
        execute_segments(driver, robot, traj, rate_hz)
    except ArmFault as exc:
        return report(ClearOutcome.EXECUTION_FAILED, str(exc), place, traj)
    return report(ClearOutcome.PLACED, f"placed in {region.name}", place, traj)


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


