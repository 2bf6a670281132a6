"""Plan a pick from a simulated capture with one of the three strategies of the experiment.

``optimised`` is :func:`optgrasp.pipeline.pick` as it is (dry run: perceive,
select, :func:`~optgrasp.grasp.planner.plan_grasp`, motion with its routes and
alternatives). The two baselines, ``position_only`` and ``thesis``
(:func:`~optgrasp.grasp.planner.plan_position_only`,
:func:`~optgrasp.grasp.planner.plan_thesis`), go through the same perception,
object choice and motion routes (ready posture, then from above), with the
baseline's single grasp. Poses in the base frame.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from optgrasp.errors import InvalidInput, NoTableFound

STRATEGIES = ("position_only", "thesis", "optimised")


def tuned_options() -> dict[str, Any]:
    """:func:`~optgrasp.pipeline.pick` options that the physics trials favour over the
    planner's defaults: the grasp point pulled to the object's centre (``centring``
    1.0 instead of 0.02, so the fingers do not pinch an edge) and 20 mm of opening kept
    free instead of 5 mm (so the open fingers do not push the object on the approach)."""
    from optgrasp.grasp.gripper import Gripper
    from optgrasp.grasp.planner import GraspWeights

    return {"weights": GraspWeights(centring=1.0), "gripper": Gripper(opening_margin=0.02)}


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


def plan_pick(robot, cloud, T_base_camera: NDArray[np.float64], strategy: str,
              q_start: NDArray[np.float64], pick_options: dict[str, Any] | None = None) -> PickPlan:
    """Plan the pick of the nearest object in ``cloud`` (camera frame, camera pose
    ``T_base_camera``) from ``q_start`` (rad) with ``strategy`` (one of
    :data:`STRATEGIES`); ``pick_options`` (e.g. ``weights``, ``gripper``) go to
    :func:`~optgrasp.pipeline.pick` for the optimised strategy."""
    if strategy not in STRATEGIES:
        raise InvalidInput(f"strategy must be one of {STRATEGIES}, got {strategy!r}")
    if pick_options and strategy != "optimised":
        raise InvalidInput(f"pick_options apply to the optimised strategy only, not {strategy!r}")
    t0 = time.perf_counter()
    if strategy == "optimised":
        from optgrasp.pipeline import pick

        rep = pick(robot, cloud, T_base_camera=T_base_camera, q_start=q_start,
                   **(pick_options or {}))
        return PickPlan(strategy, rep.state.value, rep.reason,
                        rep.trajectory if rep.state.value == "planned" else None,
                        rep.plan, rep.scene, time.perf_counter() - t0)
    return _plan_baseline(robot, cloud.transform(T_base_camera), T_base_camera, strategy,
                          q_start, t0)


def _plan_baseline(robot, cloud, T_base_camera, strategy, q_start, t0) -> PickPlan:
    from optgrasp.grasp.planner import plan_position_only, plan_thesis
    from optgrasp.motion.trajectory import Waypoint, plan_motion
    from optgrasp.perception import perceive
    from optgrasp.pipeline import (JUSTINA_READY, raised_configuration, retreat_configuration,
                                   select_object, table_box)

    def done(status, reason, **kw):
        return PickPlan(strategy, status, reason, time_s=time.perf_counter() - t0, **kw)

    try:
        scene = perceive(cloud)
    except NoTableFound as exc:
        return done("no_table", str(exc))
    if not scene.objects:
        return done("no_object", "the table holds no object", scene=scene)
    obj = scene.objects[select_object(scene, "nearest", robot.dh_base_pose[:3, 3])]
    planner = plan_position_only if strategy == "position_only" else plan_thesis
    plan = planner(robot, obj, scene)
    if not plan.success:
        why = "; ".join(f"{k}: {v}" for k, v in plan.reasons.items())
        return done("unreachable", f"no feasible grasp ({why})", plan=plan, scene=scene)
    table = table_box(scene.plane, cloud)
    via = (Waypoint(np.asarray(JUSTINA_READY, float), "ready"),)
    q_above = raised_configuration(robot, plan.pregrasp_pose, plan.q_pregrasp)
    routes = [via] + ([via + (Waypoint(q_above, "above"),)] if q_above is not None else [])
    failures = []
    for route in routes:
        traj = plan_motion(robot, q_start, plan, table=table, target=obj,
                           q_retreat=retreat_configuration(robot, plan), via=route)
        if traj.success:
            return done("planned", "", trajectory=traj, plan=plan, scene=scene)
        failures.append(f"via {'+'.join(w.name for w in route)}: {traj.status}: {traj.message}")
    return done("trajectory_invalid", "no collision-free motion (" + "; ".join(failures) + ")",
                plan=plan, scene=scene)
