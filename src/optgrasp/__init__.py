"""optgrasp: from a point cloud of a table to a grasp executed by the arm.

Heavy modules (pinocchio, casadi) are imported on first use, so that
``import optgrasp`` stays cheap.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

# public name -> module that defines it
_EXPORTS: dict[str, str] = {
    "Robot": "optgrasp.robot",
    "load_robot": "optgrasp.robot",
    "PointCloud": "optgrasp.perception.cloud",
    "load_cloud": "optgrasp.perception.cloud",
    "from_depth": "optgrasp.perception.cloud",
    "find_table": "optgrasp.perception.plane",
    "Plane": "optgrasp.perception.plane",
    "perceive": "optgrasp.perception.scene",
    "Scene": "optgrasp.perception.scene",
    "DetectedObject": "optgrasp.perception.objects",
    "make_scene": "optgrasp.perception.synthetic",
    "CATALOGUE": "optgrasp.perception.synthetic",
    "fuse_views": "optgrasp.perception.fusion",
    "build_workspace": "optgrasp.workspace",
    "Workspace": "optgrasp.workspace",
    "solve_ik": "optgrasp.ik.solve",
    "solve_ik_batch": "optgrasp.ik.batch",
    "fk_batch": "optgrasp.ik.batch",
    "IKBatchResult": "optgrasp.ik.batch",
    "IKResult": "optgrasp.ik.result",
    "IKStatus": "optgrasp.ik.result",
    "CostWeights": "optgrasp.ik.cost",
    "thesis_cost": "optgrasp.ik.cost",
    "GeometricIK": "optgrasp.ik.geometric",
    "NlpIK": "optgrasp.ik.nlp",
    "QpIK": "optgrasp.ik.qp",
    "plan_grasp": "optgrasp.grasp.planner",
    "GraspPlan": "optgrasp.grasp.results",
    "GraspCandidate": "optgrasp.grasp.results",
    "GraspWeights": "optgrasp.grasp.settings",
    "PlannerSettings": "optgrasp.grasp.settings",
    "plan_thesis": "optgrasp.grasp.baselines",
    "plan_position_only": "optgrasp.grasp.baselines",
    "Gripper": "optgrasp.grasp.gripper",
    "check_grasp": "optgrasp.grasp.checks",
    "load_problem": "optgrasp.problems",
    "pick": "optgrasp.pipeline",
    "PickReport": "optgrasp.pipeline",
    "PickState": "optgrasp.pipeline",
    "plan_motion": "optgrasp.motion.trajectory",
    "Waypoint": "optgrasp.motion.trajectory",
    "Trajectory": "optgrasp.motion.segments",
    "Segment": "optgrasp.motion.segments",
    "GripperCommand": "optgrasp.motion.segments",
    "Clearance": "optgrasp.motion.segments",
    "MotionLimits": "optgrasp.motion.settings",
    "MotionSettings": "optgrasp.motion.settings",
    "DynamixelBus": "optgrasp.hardware.bus",
    "ArmDriver": "optgrasp.hardware.arm",
    "SimulatedChain": "optgrasp.hardware.sim",
    "load_servo_map": "optgrasp.hardware.servo_map",
    "export_html": "optgrasp.viz.export",
    "ExportResult": "optgrasp.viz.export",
    "show": "optgrasp.viz.live",
    "LiveViewer": "optgrasp.viz.live",
    "build_view": "optgrasp.viz.scene",
    "SceneView": "optgrasp.viz.scene",
    "GripperShape": "optgrasp.viz.grasp",
}

__all__ = list(_EXPORTS) + ["__version__"]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'optgrasp' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
