"""Grasps in the viewer: ghost grippers for the candidates (coloured by cost) and the chosen one.

A gripper is drawn in the tool frame (z = approach, out of the palm; y = the
fingers' closing direction; origin = the grasp point between the fingertips):
two fingers along z whose inner faces are ``opening`` apart in y, the palm
behind them and a stem pointing back along -z, the boxes of
:class:`optgrasp.grasp.gripper.Gripper`. Poses are 4x4 in the robot's base frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from optgrasp.errors import InvalidInput
from optgrasp.grasp.gripper import JUSTINA_GRIPPER
from optgrasp.viz import checks, shapes
from optgrasp.viz.colors import CHOSEN, cost_colors

#: Most candidates drawn by default (the cheapest ones).
MAX_CANDIDATES = 30


@dataclass(frozen=True)
class GripperShape:
    """Gripper dimensions (m), named as in :class:`optgrasp.grasp.gripper.Gripper`
    (:data:`JUSTINA_SHAPE` is Justina's, from the planner's model). ``opening`` is the
    distance between the open fingers' inner faces, ``tip_offset`` how far the
    fingertips reach past the grasp point, ``stem_length`` the wrist drawn behind the palm."""

    finger_length: float
    finger_width: float
    finger_thickness: float
    opening: float
    tip_offset: float
    palm_width: float
    palm_height: float
    palm_depth: float
    stem_length: float = 0.06

    def __post_init__(self) -> None:
        for f in fields(self):
            checks.positive(getattr(self, f.name), f"GripperShape.{f.name}")

    @classmethod
    def from_gripper(cls, gripper: Any) -> GripperShape:
        """The shape of a planner's gripper (anything with the fields of
        :class:`optgrasp.grasp.gripper.Gripper`; ``max_opening`` gives ``opening``)."""
        if isinstance(gripper, GripperShape):
            return gripper
        values = {f.name: getattr(gripper, f.name) for f in fields(cls)
                  if f.name not in ("opening", "stem_length") and hasattr(gripper, f.name)}
        if hasattr(gripper, "max_opening"):
            values["opening"] = gripper.max_opening
        if not values:
            raise InvalidInput(f"gripper must be a GripperShape or a Gripper, got "
                               f"{type(gripper).__name__}")
        return cls(**values)

    def parts(self) -> list[tuple[str, tuple[float, float, float], NDArray[np.float64]]]:
        """``(name, box size, centre in the tool frame)`` of each box of the gripper."""
        L, t = self.finger_length, self.finger_thickness
        y = self.opening / 2 + t / 2
        z_f = self.tip_offset - L / 2
        z_p = self.tip_offset - L - self.palm_depth / 2
        z_s = z_p - self.palm_depth / 2 - self.stem_length / 2
        finger = (self.finger_width, t, L)
        return [
            ("finger_a", finger, np.array([0.0, y, z_f])),
            ("finger_b", finger, np.array([0.0, -y, z_f])),
            ("palm", (self.palm_width, self.palm_height, self.palm_depth),
             np.array([0.0, 0.0, z_p])),
            ("stem", (0.012, 0.012, self.stem_length), np.array([0.0, 0.0, z_s])),
        ]


def _justina_shape() -> GripperShape:

    return GripperShape.from_gripper(JUSTINA_GRIPPER)


#: Justina's gripper as the planner models it.
JUSTINA_SHAPE = _justina_shape()


def draw_gripper(vis: Any, pose: NDArray[np.float64], rgb: Sequence[float], opacity: float,
                 gripper: GripperShape = JUSTINA_SHAPE) -> NDArray[np.float64]:
    """A gripper at tool ``pose``; returns its box centres in the base frame."""
    centres = []
    for name, size, c in gripper.parts():
        vis[name].set_object(shapes.box(size, rgb, opacity))
        P = np.eye(4)
        P[:3, 3] = c
        vis[name].set_transform(P)
        centres.append(pose[:3, :3] @ c + pose[:3, 3])
    vis.set_transform(pose)
    return np.array(centres)


def _candidate(item: Any, name: str) -> tuple[NDArray[np.float64], float]:
    if isinstance(item, np.ndarray):
        return checks.pose(item, name), float("nan")
    pose = getattr(item, "grasp_pose", None)
    if pose is None:
        pose = getattr(item, "pose", None)
    if pose is None:
        raise InvalidInput(f"{name} has neither .grasp_pose nor .pose: {type(item).__name__}")
    cost = getattr(item, "cost", float("nan"))
    try:
        cost = float(cost)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"{name}.cost is not a number: {cost!r}") from exc
    return checks.pose(pose, f"{name}.grasp_pose"), cost


def _chosen_cost(plan: Any) -> float:
    if not bool(getattr(plan, "success", True)) or getattr(plan, "grasp_pose", None) is None:
        return float("nan")
    try:
        return float(getattr(plan, "cost", float("nan")))
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"plan.cost is not a number: {plan.cost!r}") from exc


def draw_plan(vis: Any, plan: Any, gripper: Any = JUSTINA_SHAPE,
              max_candidates: int = MAX_CANDIDATES) -> NDArray[np.float64]:
    """The plan's alternatives as ghosts coloured by cost (green for the cheapest grasp,
    the chosen one included, red for the dearest, grey without a finite cost), the
    chosen grasp solid green, its pre-grasp and lift poses (when the plan has them) as
    ghosts joined to it by lines.
    ``gripper``: a :class:`GripperShape` or a planner's ``Gripper``. Returns points
    worth keeping in view."""
    max_candidates = checks.count(max_candidates, "max_candidates")
    gripper = GripperShape.from_gripper(gripper)
    if not (hasattr(plan, "grasp_pose") or hasattr(plan, "alternatives")):
        raise InvalidInput("plan must have .grasp_pose or .alternatives (a GraspPlan), got "
                           f"{type(plan).__name__}")
    alternatives = list(getattr(plan, "alternatives", None) or ())
    cands = [_candidate(a, f"plan.alternatives[{i}]") for i, a in enumerate(alternatives)]
    keep: list[NDArray[np.float64]] = []
    if cands:
        costs = np.array([c for _, c in cands])
        order = np.argsort(np.where(np.isfinite(costs), costs, np.inf), kind="stable")
        order = order[:max_candidates]
        # the chosen grasp's cost anchors the scale: a lone alternative is red
        chosen = _chosen_cost(plan)
        colors = cost_colors(np.append(costs[order], chosen))[: order.size]
        for rank, (i, rgb) in enumerate(zip(order, colors, strict=True)):
            keep.append(draw_gripper(vis["candidates"][f"{rank:03d}"], cands[i][0], rgb, 0.35,
                                     gripper))
    grasp = getattr(plan, "grasp_pose", None)
    if grasp is not None:
        G = checks.pose(grasp, "plan.grasp_pose")
        ok = bool(getattr(plan, "success", True))
        keep.append(draw_gripper(vis["chosen"], G, CHOSEN if ok else (0.9, 0.2, 0.1),
                                 1.0 if ok else 0.5, gripper))
        for name, line in (("pregrasp", "approach"), ("lift", "lift_path")):
            pose = getattr(plan, f"{name}_pose", None)
            if pose is None:
                continue
            P = checks.pose(pose, f"plan.{name}_pose")
            keep.append(draw_gripper(vis[name], P, CHOSEN, 0.3, gripper))
            vis[line].set_object(shapes.segments(P[None, :3, 3], G[None, :3, 3],
                                                 np.array([CHOSEN])))
    return np.concatenate(keep) if keep else np.zeros((0, 3))
