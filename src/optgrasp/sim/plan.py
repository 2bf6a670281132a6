"""The three grasp strategies of the experiment, and dry-run pick plans with them.

Each strategy is :func:`optgrasp.pipeline.pick` (perceive, select, plan the
grasp, motion with its routes and alternatives; then, given a driver such as
:class:`~optgrasp.sim.driver.SimArm`, execute) with its own grasp planner
(:func:`strategy_planner`): :func:`~optgrasp.grasp.planner.plan_grasp` (``optimised``),
:func:`~optgrasp.grasp.baselines.plan_position_only` and
:func:`~optgrasp.grasp.baselines.plan_thesis` (their single grasp). Poses in the
base frame.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from optgrasp.errors import InvalidInput
from optgrasp.grasp.baselines import plan_position_only, plan_thesis
from optgrasp.grasp.planner import plan_grasp
from optgrasp.grasp.settings import GraspWeights
from optgrasp.pipeline import pick

STRATEGIES = ("position_only", "thesis", "optimised")


def tuned_options() -> dict[str, Any]:
    """:func:`~optgrasp.pipeline.pick` options of the experiment's "tuned" column: the
    grasp point pulled harder to the object's centre (``centring`` 1.0 instead of 0.02),
    an example of weights tuned for a task."""

    return {"weights": GraspWeights(centring=1.0)}


@dataclass(frozen=True, eq=False)
class PickPlan:
    """A planned pick: ``status`` "planned" or the stage that failed ("no_table",
    "no_object", "unreachable", "trajectory_invalid"), ``reason``, the ``trajectory``
    to execute (None unless planned), the grasp ``plan``, the perceived ``scene`` and
    the planning time (s)."""

    strategy: str
    status: str
    reason: str
    trajectory: Any = None
    plan: Any = None
    scene: Any = None
    time_s: float = 0.0

    @property
    def ok(self) -> bool:
        return self.status == "planned"


def strategy_planner(strategy: str, pick_options: dict[str, Any] | None = None):
    """The grasp planner of ``strategy`` (one of :data:`STRATEGIES`) for
    :func:`~optgrasp.pipeline.pick`; InvalidInput for an unknown strategy or for
    ``pick_options`` given to another strategy than the optimised one."""

    if strategy not in STRATEGIES:
        raise InvalidInput(f"strategy must be one of {STRATEGIES}, got {strategy!r}")
    if pick_options and strategy != "optimised":
        raise InvalidInput(f"pick_options apply to the optimised strategy only, not {strategy!r}")
    return {"position_only": plan_position_only, "thesis": plan_thesis,
            "optimised": plan_grasp}[strategy]


def plan_pick(robot, cloud, T_base_camera: NDArray[np.float64], strategy: str,
              q_start: NDArray[np.float64], pick_options: dict[str, Any] | None = None) -> PickPlan:
    """Plan the pick of the nearest object in ``cloud`` (camera frame, camera pose
    ``T_base_camera``) from ``q_start`` (rad) with ``strategy`` (one of
    :data:`STRATEGIES`), through :func:`~optgrasp.pipeline.pick` as a dry run with the
    strategy's grasp planner; ``pick_options`` (e.g. ``weights``, ``gripper``) go to
    ``pick`` for the optimised strategy."""

    planner = strategy_planner(strategy, pick_options)
    t0 = time.perf_counter()
    rep = pick(robot, cloud, T_base_camera=T_base_camera, q_start=q_start, planner=planner,
               **(pick_options or {}))
    planned = rep.state.value == "planned"
    return PickPlan(strategy, rep.state.value, rep.reason, rep.trajectory if planned else None,
                    rep.plan, rep.scene, time.perf_counter() - t0)
