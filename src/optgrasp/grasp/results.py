"""What the grasp planners return: a solved candidate, and the plan (the chosen grasp and
what else was considered). Poses 4x4 in the base frame, configurations in rad."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True, eq=False)
class GraspCandidate:
    """One solved variant: poses (base frame), configurations (rad), cost by term.

    ``theta`` = (psi, alpha, s, h) of :mod:`optgrasp.grasp.candidates`.
    """

    family: str
    label: str
    grasp_pose: NDArray[np.float64]
    pregrasp_pose: NDArray[np.float64]
    lift_pose: NDArray[np.float64]
    q: NDArray[np.float64]
    q_pregrasp: NDArray[np.float64]
    q_lift: NDArray[np.float64]
    cost: float
    cost_terms: dict[str, float]
    theta: NDArray[np.float64]
    iterations: int


@dataclass(frozen=True, eq=False)
class GraspPlan:
    """The chosen grasp and what else was considered.

    ``success``; the grasp, pre-grasp and lift poses (4x4, base frame, with
    ``robot.fk(q) == grasp_pose``) and configurations (rad), all None without
    success; ``cost`` (inf without success) and ``cost_terms``; ``family``
    and ``label`` (family@symmetry); ``alternatives``: the other feasible
    grasps, cheapest first; ``reasons``: family -> why it has no grasp;
    ``strategy``; timings (s) and the settings that produced the plan; ``best`` the chosen
    :class:`GraspCandidate` (None without success).
    """

    success: bool
    grasp_pose: NDArray[np.float64] | None
    pregrasp_pose: NDArray[np.float64] | None
    lift_pose: NDArray[np.float64] | None
    q: NDArray[np.float64] | None
    q_pregrasp: NDArray[np.float64] | None
    q_lift: NDArray[np.float64] | None
    cost: float
    cost_terms: dict[str, float]
    family: str
    label: str
    alternatives: tuple[GraspCandidate, ...]
    reasons: dict[str, str]
    strategy: str
    time_s: float
    timings: dict[str, float] = field(default_factory=dict)
    settings: dict = field(default_factory=dict, repr=False)
    best: GraspCandidate | None = field(default=None, repr=False)

    @property
    def thesis_cost(self) -> float:
        """The thesis' joint-magnitude cost of ``q`` (inf without success)."""
        return self.cost_terms.get("joint", math.inf) if self.success else math.inf


def failed_plan(strategy: str, reasons: dict[str, str], t0: float, timings=None, settings=None,
                alternatives=()) -> GraspPlan:
    """A plan without a grasp: why not per family; ``t0`` the start (perf_counter, s)."""
    return GraspPlan(False, None, None, None, None, None, None, math.inf, {}, "", "",
                     tuple(alternatives), reasons, strategy, time.perf_counter() - t0,
                     timings or {}, settings or {})


def plan_of(c: GraspCandidate, alternatives, reasons, strategy, t0, timings, settings):
    """The plan of candidate ``c``, with the other feasible ones as ``alternatives``."""
    return GraspPlan(True, c.grasp_pose, c.pregrasp_pose, c.lift_pose, c.q, c.q_pregrasp, c.q_lift,
                     c.cost, c.cost_terms, c.family, c.label, tuple(alternatives), reasons,
                     strategy, time.perf_counter() - t0, timings, settings, c)
