"""Grasp selection: gripper model, candidate families, the optimising planner and baselines."""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {
    "Gripper": "optgrasp.grasp.gripper",
    "JUSTINA_GRIPPER": "optgrasp.grasp.gripper",
    "GraspTarget": "optgrasp.grasp.target",
    "grasp_target": "optgrasp.grasp.target",
    "FAMILIES": "optgrasp.grasp.candidates",
    "variants": "optgrasp.grasp.candidates",
    "GraspPlan": "optgrasp.grasp.results",
    "GraspCandidate": "optgrasp.grasp.results",
    "GraspWeights": "optgrasp.grasp.settings",
    "PlannerSettings": "optgrasp.grasp.settings",
    "plan_grasp": "optgrasp.grasp.planner",
    "plan_thesis": "optgrasp.grasp.baselines",
    "plan_position_only": "optgrasp.grasp.baselines",
    "check_grasp": "optgrasp.grasp.checks",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'optgrasp.grasp' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)
