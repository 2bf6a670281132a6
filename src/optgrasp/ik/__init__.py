"""Inverse kinematics: closed-form (Justina), NLP (CasADi, any arm) and QP differential IK.

``solve_ik(robot, target)`` is the entry point; every solver returns an
:class:`IKResult` and shares the thesis' cost of :mod:`optgrasp.ik.cost`.
"""

from __future__ import annotations

import importlib
from typing import Any

from optgrasp.ik.cost import CostWeights, thesis_cost, total_cost
from optgrasp.ik.result import IKResult, IKStatus, check_target
from optgrasp.ik.solve import get_solver, solve_ik

_LAZY = {"GeometricIK": "optgrasp.ik.geometric", "NlpIK": "optgrasp.ik.nlp",
         "QpIK": "optgrasp.ik.qp", "solve_ik_batch": "optgrasp.ik.batch",
         "fk_batch": "optgrasp.ik.batch", "IKBatchResult": "optgrasp.ik.batch"}

__all__ = ["CostWeights", "GeometricIK", "IKBatchResult", "IKResult", "IKStatus", "NlpIK", "QpIK",
           "check_target", "fk_batch", "get_solver", "solve_ik", "solve_ik_batch", "thesis_cost",
           "total_cost"]


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'optgrasp.ik' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)
