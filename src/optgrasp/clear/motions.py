"""The clearing's motions with an object in the hand or just released: the carry to a place
and back, the way an object is put back where it was picked, their execution on a driver.

Joint values in rad, poses 4x4 in the robot's base frame, metres.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from optgrasp.collision.geometry import (
    BoxObstacle,
    arm_geometry,
    arm_geometry_unavailable,
    attached_box,
    clearance,
    grown,
)
from optgrasp.collision.obstacles import Obstacles, box_obstacle
from optgrasp.collision.selfcollision import self_contact
from optgrasp.errors import BusError, InvalidInput
from optgrasp.grasp.gripper import JUSTINA_GRIPPER
from optgrasp.grasp.place import HeldObject, PlacePlan, PlaceSettings
from optgrasp.ik.solve import solve_ik
from optgrasp.motion.pick_motion import raised_configuration
from optgrasp.motion.route import find_route
from optgrasp.motion.segments import GripperCommand
from optgrasp.motion.settings import MotionSettings
from optgrasp.motion.trajectory import OBJECT_ARM, OBJECT_NONE, Waypoint, plan_motion


class ArmFault(Exception):
    """The arm or the gripper failed while carrying or releasing; ``released``: after the
    first open of the gripper (the release), ``readings`` the fingers read back before."""

    def __init__(self, message: str, released: bool = False, readings: tuple = ()) -> None:
        super().__init__(message)
        self.released, self.readings = released, readings


def put_back_motion(robot, q_start, pick_traj, held: HeldObject, table, obstacles=None,
                    settings=None, q_home=None):
    """The way back from ``q_start`` (rad, holding ``held``, where the pick left the arm) to
    the pick's lift and grasp configurations, the release (the gripper opens 2 cm wider
    than the object, at most fully), then the pick's way in backwards to where it started,
    and ``q_home``: the pick's own checked lines walked backwards, checked again against
    ``table`` and ``obstacles`` (base frame). Its ``success`` False says why it cannot be
    taken."""
    settings = MotionSettings() if settings is None else settings
    q_of = {seg.name: seg.q_to for seg in pick_traj.segments if not seg.is_hold}
    width = held.release_width(JUSTINA_GRIPPER, PlaceSettings().release_gap)
    # near its spot, as the lift it reverses: the object's own box, not grown by carry_pad
    steps = [Waypoint(q_of["lift"], "put_back", near=True, object_shapes=OBJECT_NONE,
                      carry=True),
             Waypoint(q_of["grasp"], "put_down", near=True, object_shapes=OBJECT_NONE),
             *_let_go_and_back(pick_traj, q_of["grasp"], width, settings, "let_go"),
             _wp(q_start if q_home is None else q_home, "home")]
    target = BoxObstacle(robot.fk(np.asarray(q_start, float)) @ held.T_tool_object,
                         np.asarray(held.extents))
    return plan_motion(robot, q_start, steps, table=table, target=target,
                       obstacles=obstacles, settings=settings)


def _let_go_and_back(pick_traj, q_grasp, width: float, settings, name: str) -> list[Waypoint]:
    """At ``q_grasp`` the gripper opens to ``width`` (m), then every segment of the pick's
    way in, from the grasp back to where the pick started."""
    segs = [seg for seg in pick_traj.segments if not seg.is_hold]
    steps = [Waypoint(q_grasp, name, hold=settings.gripper_time,
                      gripper=GripperCommand("open", float(width)), object_shapes=OBJECT_NONE)]
    way_in = segs[:next(i for i, seg in enumerate(segs) if seg.name == "grasp") + 1]
    return steps + [Waypoint(seg.q_from, f"back_{seg.name}", near=seg.near,
                             object_shapes=OBJECT_NONE) for seg in reversed(way_in)]


def withdraw_motion(robot, q_start, pick_traj, table, obstacles=None, settings=None,
                    q_home=None):
    """The way out of a grasp that holds nothing: at ``q_start`` (rad, the arm where the
    pick's close left it) the gripper opens to the pick's approach width, then the pick's
    way in is walked backwards to where it started, and on to ``q_home`` (default
    ``q_start``); checked against ``table`` and ``obstacles`` (base frame)."""
    settings = MotionSettings() if settings is None else settings
    q_start = np.asarray(q_start, float)
    steps = [*_let_go_and_back(pick_traj, q_start, settings.open_width, settings, "reopen"),
             _wp(q_start if q_home is None else q_home, "home")]
    return plan_motion(robot, q_start, steps, table=table, obstacles=obstacles,
                       settings=settings)


def return_motion(robot, q_start, q_home, table, obstacles=None, target=None, q_ready=None,
                  settings=None):
    """The way from ``q_start`` (rad; the hand empty, lifted off the table) to ``q_home``:
    straight, through ``q_ready`` (rad, optional), or along a searched route; every arm
    shape but the fingers keeps clear of ``target`` (the object that was not held, base
    frame), all of ``table`` and ``obstacles``. The first that passes its checks, else the
    last tried with every reason in its message."""
    settings = MotionSettings() if settings is None else settings
    q_start, q_home = np.asarray(q_start, float), np.asarray(q_home, float)

    def arm(q, name):
        return Waypoint(q, name, object_shapes=OBJECT_ARM)

    ways = [[arm(q_home, "home")]]
    if q_ready is not None:
        ways.append([arm(q_ready, "ready"), arm(q_home, "home")])
    why, traj = [], None
    for k in range(len(ways) + 1):
        if k == len(ways):  # searched last, only when the others failed
            found = find_route(robot, q_start, q_home, table=table, obstacles=obstacles,
                               motion=settings)
            if not found.success:
                why.append(f"no searched route: {found.message}")
                break
            ways.append([arm(q, f"home{i + 1}") for i, q in enumerate(found.vias)]
                        + [arm(q_home, "home")])
        traj = plan_motion(robot, q_start, ways[k], table=table, target=target,
                           obstacles=obstacles, settings=settings)
        if traj.success:
            return traj
        why.append(f"way {k + 1}: {traj.message}")
    return replace(traj, message="; ".join(why))


def carry_motion(robot, q_start, place: PlacePlan, held: HeldObject, table,
                 settings=None, q_home=None, q_ready=None, obstacles=None):
    """The trajectory from ``q_start`` (rad, holding ``held``) to ``place``'s pre-place, down
    to the place, the release (the gripper opens to ``place.release_width``) and the
    withdrawal, then out of the bin and through ``q_ready`` (rad, optional; the posture pick
    passes on its way out) to ``q_home`` (default ``q_start``); the arm and the carried
    object are checked against ``table`` (a box, base frame) and ``obstacles``
    (:class:`~optgrasp.collision.obstacles.Obstacles`: what is left on the table and in the
    bin). The ways there (:func:`_ways_there`): straight, raised and across, through the
    ready posture, or along a route searched with the object in the hand; the ways home:
    straight, back through ``q_start``, or along a searched route
    (:func:`~optgrasp.motion.route.find_route`, searched only when a pair needs it: after the
    first way there failed with the other two). The first pair that is clear of the table,
    the obstacles and the bin's walls (:func:`walls_hit`), else the first tried."""

    settings = MotionSettings() if settings is None else settings
    q_start = np.asarray(q_start, float)
    q_home = q_start if q_home is None else np.asarray(q_home, float)
    target = BoxObstacle(robot.fk(q_start) @ held.T_tool_object, np.asarray(held.extents))
    release = GripperCommand("open", float(place.release_width))
    steps = [Waypoint(place.q_preplace, "carry", object_shapes=OBJECT_NONE, carry=True),
             Waypoint(place.q, "place", near=True, object_shapes=OBJECT_NONE, carry=True),
             Waypoint(place.q, "release", hold=settings.gripper_time, gripper=release,
                      object_shapes=OBJECT_NONE),
             Waypoint(place.q_retreat, "withdraw", near=True, object_shapes=OBJECT_NONE)]
    q_out = raised_configuration(robot, place.retreat_pose, place.q_retreat, 0.10)
    if q_out is None or self_contact(robot, (q_out,)):
        q_out = place.q_preplace  # checked by plan_place
    steps.append(Waypoint(q_out, "lift_out", near=True, object_shapes=OBJECT_NONE))
    # the ways home: through the ready posture, back over the table first, or searched
    # (only once the two before it failed with the first way there: a search costs seconds)
    ready = [] if q_ready is None else [_wp(q_ready, "ready")]
    fixed = [[*ready, _wp(q_home, "home")], [_wp(q_start, "back"), *ready, _wp(q_home, "home")]]
    searched = _Once(lambda: find_route(robot, steps[-1].q, q_home, table=table,
                                        obstacles=obstacles, target=place.region.bounds(),
                                        motion=settings))

    def backs():
        yield from fixed
        if searched().success:
            yield [_wp(q, f"home{i + 1}") for i, q in enumerate(searched().vias)] + \
                [_wp(q_home, "home")]

    first, walls, why = None, place.region.walls(), []
    for k, (there, back) in enumerate(_ways(robot, q_start, place, table, settings, target,
                                             obstacles, q_ready, backs)):
        traj = plan_motion(robot, q_start, [*there, *steps, *back], table=table,
                           target=target, obstacles=obstacles, settings=settings)
        if traj.success:
            hit = walls_hit(robot, traj, walls, settings.object_margin)
            if not hit:
                return traj
            traj = replace(traj, status="object_collision", message=hit)
        first = first or traj
        why.append(f"route {k + 1}: {traj.message}")
    if searched.done and not searched().success:
        why.append(f"no searched way home: {searched().message}")
    return replace(first, message="; ".join(why))


class _Once:
    """``fn()`` called on the first call only, its result kept; ``done`` once it ran."""

    def __init__(self, fn) -> None:
        self.fn, self.done, self.value = fn, False, None

    def __call__(self):
        if not self.done:
            self.value, self.done = self.fn(), True
        return self.value


def _wp(q, name: str, carry: bool = False) -> Waypoint:
    return Waypoint(q, name, object_shapes=OBJECT_NONE, carry=carry)


def _ways_there(robot, q_start, place, q_ready) -> list[list[Waypoint]]:
    """The ways from ``q_start`` to the pre-place tried first: straight; up 0.15 m (or
    less, near the top of the reach), across above the pre-place (directly, or through
    tool poses on the line between) and down; up and through the ready posture."""
    theres = [[]]
    q_up = next((q for h in (0.15, 0.06, 0.03)
                 if (q := raised_configuration(robot, robot.fk(q_start), q_start, h))
                 is not None), None)
    q_high = raised_configuration(robot, place.preplace_pose, place.q_preplace, 0.15)
    rise = [] if q_up is None else [_wp(q_up, "raise", carry=True)]
    if q_up is not None and q_high is not None:
        theres.append([*rise, _wp(q_high, "across", carry=True)])
        between = _vias_between(robot, q_up, q_high, 2)
        if between:
            theres.append([*rise, *[_wp(q, f"across{i + 1}", carry=True)
                                    for i, q in enumerate(between)],
                           _wp(q_high, "across", carry=True)])
    if q_ready is not None:
        theres.append([*rise, _wp(q_ready, "carry_ready", carry=True)])
    return theres


def _ways(robot, q_start, place, table, settings, target, obstacles, q_ready, backs):
    """Every (way there, way home) pair (``backs()`` yields the ways home), then, only when
    asked for (the others failed), a searched way there (the arm and the object in the hand
    clear of the table, the obstacles and the arm itself) with each way home."""
    yield from ((t, b) for t in _ways_there(robot, q_start, place, q_ready) for b in backs())
    held = None
    if not arm_geometry_unavailable(robot):
        held = attached_box(arm_geometry(robot), grown(target, settings.carry_pad), q_start)
    # the arm kept off the whole bin as walls_hit wants it, the object off its walls
    to = find_route(robot, q_start, place.q_preplace, table=table,
                    target=place.region.bounds(), obstacles=with_walls(obstacles, place.region),
                    held=held, motion=settings)
    if to.success and len(to.vias):
        there = [_wp(q, f"carry_via{i + 1}", carry=True) for i, q in enumerate(to.vias)]
        yield from ((there, b) for b in backs())


def with_walls(obstacles: Obstacles, region) -> Obstacles:
    """``obstacles`` and the walls of ``region`` (a PlaceRegion; a bin's, none for a table
    region), named "the bin's wall 1", ..."""
    return Obstacles([*obstacles.items, *(box_obstacle(w, name=f"the bin's wall {i + 1}")
                                          for i, w in enumerate(region.walls()))])


def _vias_between(robot, q_a, q_b, n: int) -> list:
    """``n`` configurations whose tool poses lie evenly between those of ``q_a`` and ``q_b``
    (positions on the line, orientations slerped; base frame), each solved near the last;
    [] when one has no solution."""
    A, B = robot.fk(q_a), robot.fk(q_b)
    slerp = Slerp([0.0, 1.0], Rotation.from_matrix([A[:3, :3], B[:3, :3]]))
    out, seed = [], np.asarray(q_a, float)
    for k in range(1, n + 1):
        s = k / (n + 1)
        T = np.eye(4)
        T[:3, :3] = slerp([s]).as_matrix()[0]
        T[:3, 3] = (1 - s) * A[:3, 3] + s * B[:3, 3]
        res = solve_ik(robot, T, method="qp", seed=seed)
        if not res.success:
            return []
        out.append(res.q)
        seed = res.q
    return out


def walls_hit(robot, traj, walls, margin: float) -> str:
    """Why an arm shape comes closer than ``margin`` (m) to one of ``walls`` (boxes, base
    frame: a bin's) along ``traj`` (sampled as the trajectory check samples), or ""."""

    if not walls or arm_geometry_unavailable(robot):
        return ""
    geom = arm_geometry(robot)
    step = traj.settings.check_step
    for seg in traj.segments:
        if seg.is_hold or seg.duration <= 0.0:
            continue
        n = int(np.ceil(seg.duration / (step / float(np.max(seg.velocity_limit))))) + 1
        t = np.linspace(0.0, seg.duration, n)
        poses = geom.poses(seg.states(t)[0])
        for w in walls:
            d, i, k = clearance(w, geom.shapes, poses)
            if d < margin:
                return (f"segment {seg.name!r}: {geom.shapes[k].name} is {d * 1e3:.1f} mm from "
                        f"the bin at t = {t[i]:.3f} s (margin {margin * 1e3:.1f} mm)")
    return ""


def execute_segments(driver, robot, traj, rate_hz: float, watch: bool = False) -> tuple:
    """Stream ``traj``'s segments to ``driver``: each gripper command first (an open to its
    width), a hold as a wait; ArmFault when the arm or the gripper fails (the arm held).
    With ``watch``, the fingers are read back after every moving segment before the first
    open (those that carry the object): returns (segment name, GripperState) pairs."""
    readings, opened = [], False
    try:
        for seg in traj.segments:
            if seg.gripper is not None:
                if seg.gripper.action == "open":
                    opened = True
                    driver.open_gripper(width=seg.gripper.width)
                else:
                    driver.close_gripper()
            if seg.is_hold:
                driver.wait(seg.duration)
                continue
            if seg.duration <= 0.0:
                continue
            n = max(int(np.ceil(seg.duration * rate_hz)), 1)
            t = np.linspace(0.0, seg.duration, n + 1)
            q, qd = seg.states(t)[:2]
            rep = driver.execute_samples(t, np.clip(q, robot.lower, robot.upper), qd,
                                         rate_hz=rate_hz)
            if not rep.ok:
                raise ArmFault(f"{seg.name}: {rep.status}: {rep.error}", opened,
                               tuple(readings))
            if watch and not opened:
                readings.append((seg.name, driver.read_gripper()))
    except (BusError, InvalidInput) as exc:
        try:
            driver.stop(torque_off=False)
        except BusError:
            pass
        raise ArmFault(f"{getattr(seg, 'name', 'start')}: {exc}", opened,
                       tuple(readings)) from None
    return tuple(readings)
