"""The pick's trajectory and its fallbacks: via points, a raised approach, a searched route,
the plan's alternative grasps, and staying at the lift when the retreat collides.

Joint values in rad, poses 4x4 in the robot's base frame, distances in m.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from optgrasp.collision.obstacles import Obstacles
from optgrasp.ik.solve import solve_ik
from optgrasp.motion.route import find_route
from optgrasp.motion.segments import SegmentStatus, Trajectory
from optgrasp.motion.settings import MotionSettings
from optgrasp.motion.trajectory import Waypoint, plan_motion
from optgrasp.outcome import Infeasible

#: segment statuses of a collision on the way to the pre-grasp, which a searched route avoids
_TRANSIT_COLLISIONS = (SegmentStatus.TABLE_COLLISION, SegmentStatus.OBJECT_COLLISION,
                       SegmentStatus.OBSTACLE_COLLISION, SegmentStatus.SELF_COLLISION)


@dataclass(frozen=True)
class PickMotion:
    """Result of :func:`plan_pick_motion`: the trajectory (the first that passed every check,
    else the last one tried), which grasp it goes to (0 the plan's best, k its
    ``alternatives[k - 1]``; None when none passed), and why each failed attempt failed."""

    trajectory: Trajectory | None
    grasp_index: int | None
    attempts: tuple[str, ...]

    @property
    def success(self) -> bool:
        return self.grasp_index is not None

    @property
    def reason(self) -> str:
        if self.success:
            return ""
        return "no collision-free motion for any grasp (" + "; ".join(self.attempts) + ")"


def plan_pick_motion(robot, q_start, plan, *, table: Any, target: Any,
                     obstacles: Obstacles | None = None, via: Sequence[Waypoint] = (),
                     retreat: float = 0.10, above: float = 0.10,
                     settings: MotionSettings | None = None) -> PickMotion:
    """The pick's trajectory from ``q_start`` for ``plan`` (a grasp plan with
    ``alternatives``): for each grasp, the route through ``via``, then through the
    pre-grasp raised by ``above``, then a searched collision-free route
    (:func:`~optgrasp.motion.route.find_route`); each carries the lifted object
    ``retreat`` back toward the body, or stays at the lift pose when that move collides.
    ``table``, ``target`` and ``obstacles`` (the scene's other objects) are those of
    :func:`~optgrasp.motion.trajectory.plan_motion`."""
    attempts: list[str] = []
    traj = None
    for k, grasp in enumerate((plan, *plan.alternatives)):
        traj = _motion_to(robot, q_start, grasp, tuple(via), (table, target, obstacles),
                          retreat, above, settings, attempts)
        if traj.success:
            return PickMotion(traj, k, tuple(attempts))
    return PickMotion(traj, None, tuple(attempts))


def _motion_to(robot, q_start, grasp, via, scene, retreat, above, settings,
               attempts: list[str]) -> Trajectory:
    """The first trajectory to ``grasp`` that passes, else the last one tried; every
    failure is appended to ``attempts``. ``scene``: (table, target, obstacles)."""
    table, target, obstacles = scene
    q_retreat = retreat_configuration(robot, grasp, retreat)
    q_above = raised_configuration(robot, grasp.pregrasp_pose, grasp.q_pregrasp, above)
    routes = [via] + ([via + (Waypoint(q_above, "above"),)] if q_above is not None else [])
    transit_blocked, searched_once = False, False
    while routes:
        route = routes.pop(0)
        for q_ret in (q_retreat, grasp.q_lift):
            traj = plan_motion(robot, q_start, grasp, table=table, target=target,
                               obstacles=obstacles, q_retreat=q_ret, via=route,
                               settings=settings)
            if traj.success:
                return traj
            attempts.append(f"{grasp.label} via {'+'.join(w.name for w in route) or 'none'}"
                            f"{'' if q_ret is q_retreat else ' without the retreat'}: "
                            f"{traj.status}: {traj.message}")
            if _failed_segment(traj) != "retreat":
                break  # staying at the lift pose cannot help
        transit_blocked |= _blocked_in_transit(traj, route)
        if not routes and transit_blocked and not searched_once:
            # once: a searched route whose trajectory still fails is not searched again
            searched_once = True
            searched = searched_route(robot, q_start, via, grasp, scene, settings)
            if isinstance(searched, Infeasible):
                attempts.append(f"{grasp.label} via a searched route: {searched.reason}")
            else:
                routes.append(searched)
    return traj


def _failed_segment(traj: Trajectory) -> str | None:
    """Name of the first segment of ``traj`` that failed its checks, if any."""
    return next((seg.name for seg in traj.segments if seg.status is not SegmentStatus.OK), None)


def _blocked_in_transit(traj: Trajectory, route) -> bool:
    """Whether ``traj`` collides on its way to the pre-grasp (a via segment or the approach)."""
    names = {w.name for w in route} | {"approach"}
    return any(seg.status in _TRANSIT_COLLISIONS and seg.name in names for seg in traj.segments)


def searched_route(robot, q_start, via, grasp, scene,
                   settings: MotionSettings | None) -> tuple[Waypoint, ...] | Infeasible:
    """``via`` followed by the via points of a collision-free route from its last
    configuration (or ``q_start``) to the grasp's pre-grasp configuration, past ``scene``
    (table, target, obstacles)."""
    table, target, obstacles = scene
    q_from = via[-1].q if via else q_start
    found = find_route(robot, q_from, grasp.q_pregrasp, table=table, target=target,
                       obstacles=obstacles, motion=settings)
    if not found.success:
        return Infeasible(found.message)
    if len(found.vias) == 0:
        return Infeasible("the straight move to the pre-grasp is clear; the collision is in a "
                          "later segment")
    return tuple(via) + tuple(Waypoint(q, f"route{i + 1}") for i, q in enumerate(found.vias))


def _shifted_configuration(robot, pose, q_seed, offset) -> NDArray[np.float64] | None:
    """A configuration for ``pose`` translated by ``offset`` (m, base frame): followed
    from ``q_seed`` by the differential solver, else the lowest-cost one; None when the
    pose has no solution."""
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
