"""The two strategies the optimising planner replaces, for comparison: the old Justina
strategy (:func:`plan_position_only`) and the thesis' (:func:`plan_thesis`, Algorithm 4
angles and the closed-form IK). Both return a :class:`~optgrasp.grasp.results.GraspPlan`;
poses 4x4 in the base frame, joint values in rad."""

from __future__ import annotations

import math
import time
from dataclasses import asdict, replace

import numpy as np
from numpy.typing import NDArray

from optgrasp.errors import InvalidInput
from optgrasp.grasp import candidates as cand
from optgrasp.grasp.gripper import Gripper
from optgrasp.grasp.results import GraspCandidate, GraspPlan, failed_plan, plan_of
from optgrasp.grasp.settings import PlannerSettings, check_inputs
from optgrasp.grasp.target import GraspTarget, grasp_target
from optgrasp.grasp.warmstart import WarmStarter, offset_poses
from optgrasp.ik.cost import CostWeights, thesis_cost
from optgrasp.perception.orientation import thesis_grasp_angles

#: The old strategy's fixed hand: approach straight forward (base +x), fingers closing along
#: base y, tool x pointing down: the side family's nominal hand.
FIXED_HAND = cand.R_FAMILY["side"]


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
                weights: CostWeights, ik_search: str = "grid"):
    G = np.eye(4)
    G[:3, :3] = R
    G[:3, 3] = target.centroid
    P, L = offset_poses(target, G, settings.pregrasp_distance, settings.lift_height)
    warm = WarmStarter(robot, settings, weights, search=ik_search)
    res = warm.ik(G)
    info = {"planner": asdict(settings), "gripper": asdict(gripper)}
    if not res.success:
        return failed_plan(strategy, {family: f"unreachable: IK {res.status.value}"}, t0, {}, info)
    out = [res.q]
    for name, T in (("pre-grasp", P), ("lift", L)):
        r2 = warm.ik(T, res.q)
        if not r2.success:
            return failed_plan(strategy, {family: f"unreachable: {name} IK {r2.status.value}"},
                           t0, {}, info)
        out.append(r2.q)
    q, qp, ql = out
    cost = float(thesis_cost(q, weights))
    c = GraspCandidate(family, family, robot.fk(q), robot.fk(qp), robot.fk(ql), q, qp, ql, cost,
                       {"joint": cost}, np.full(4, np.nan), 0)
    return plan_of(c, (), {}, strategy, t0, {}, info)


def plan_position_only(robot, obj, scene=None, gripper: Gripper | None = None, *,
                       settings: PlannerSettings | None = None, camera_pose=None,
                       weights: CostWeights | None = None, q_current=None) -> GraspPlan:
    """The old Justina strategy: the object's centroid with a fixed hand orientation
    (:data:`FIXED_HAND`: approach along base +x) and the closed-form IK (any arm: NLP).
    ``q_current`` is accepted, as :func:`plan_grasp` takes it, and not used."""
    t0 = time.perf_counter()
    gripper, _, settings, _ = check_inputs(robot, gripper, None, settings, None)
    target = grasp_target(obj, scene, camera_pose)
    return _fixed_plan(robot, target, FIXED_HAND, "side", "position_only", gripper, settings,
                       t0, weights or CostWeights())


def plan_thesis(robot, obj, scene=None, gripper: Gripper | None = None, *,
                settings: PlannerSettings | None = None, camera_pose=None,
                weights: CostWeights | None = None, q_current=None,
                ik_search: str = "grid") -> GraspPlan:
    """The thesis' strategy: Algorithm 4 angles of the object's PCA axes
    (:func:`thesis_hand`) with the tool point (0.165 m beyond the wrist centre) at the
    object's centroid, and the closed-form IK (any arm: NLP). When the grasp, pre-grasp or
    lift of that hand is out of reach, its half turn about the approach
    (:data:`HALF_TURN`) is tried (the thesis' IK turns the wrist by pi to stay within the
    limits). ``q_current`` is accepted, as :func:`plan_grasp` takes it, and not used.
    ``ik_search``: the closed-form IK's search over the elbow angle, ``"grid"`` (sampled,
    as on the thesis' robot) or ``"golden"`` (the compiled search ``solve_ik`` runs)."""
    t0 = time.perf_counter()
    if ik_search not in ("grid", "golden"):
        raise InvalidInput(f"ik_search must be 'grid' or 'golden', got {ik_search!r}")
    gripper, _, settings, _ = check_inputs(robot, gripper, None, settings, None)
    target = grasp_target(obj, scene, camera_pose)
    axes = np.asarray(getattr(obj, "axes", None), dtype=float)
    if axes.shape != (3, 3) or not np.all(np.isfinite(axes)):
        raise InvalidInput(f"object has no finite (3, 3) PCA axes: {getattr(obj, 'axes', None)!r}")
    if camera_pose is not None:
        axes = axes @ np.asarray(camera_pose, float)[:3, :3].T
    R, family = thesis_hand(axes, target.table_normal)
    plan = _fixed_plan(robot, target, R, family, "thesis", gripper, settings, t0,
                       weights or CostWeights(), ik_search)
    if plan.success:
        return plan
    turned = _fixed_plan(robot, target, R @ HALF_TURN, family, "thesis", gripper, settings, t0,
                         weights or CostWeights(), ik_search)
    return turned if turned.success else replace(plan, time_s=time.perf_counter() - t0)
