"""IK results, target validation and pose errors shared by every solver."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgrasp.ik.cost import DEFAULT_WEIGHTS, thesis_cost
from optgrasp.poses import check_pose, pose_errors

#: Default tolerances: tool position (m) and orientation (rad).
POSITION_TOLERANCE = 1e-4
ORIENTATION_TOLERANCE = 1e-3


class IKStatus(StrEnum):
    """Outcome of an IK search."""

    SOLVED = "solved"
    UNREACHABLE = "unreachable"          # rejected: no in-limit solution exists / outside workspace
    NO_CONVERGENCE = "no_convergence"    # the search ended without meeting the tolerances


@dataclass(frozen=True)
class IKResult:
    """One IK answer.

    ``q`` (rad) is within the joint limits whenever it is not ``None`` (the best
    attempt when not solved); the errors are measured by pinocchio FK of ``q``
    against the target (metres, radians; ``inf`` without ``q``); ``cost`` is the
    thesis cost of ``q``; ``time_s`` the wall time of the solve.
    """

    status: IKStatus
    q: NDArray[np.float64] | None
    position_error: float
    orientation_error: float
    cost: float
    iterations: int
    time_s: float
    method: str
    detail: str = ""
    settings: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def success(self) -> bool:
        """True when the status is ``solved``."""
        return self.status is IKStatus.SOLVED


def check_target(target: ArrayLike, name: str = "target", tol: float = 1e-6) -> NDArray[np.float64]:
    """``target`` as a 4x4 rigid transform, orthonormal to ``tol`` (an IK target is held
    to a tighter tolerance than :func:`~optgrasp.poses.check_pose`'s default).

    A float64 4x4 array that passes is checked on its 16 numbers directly and returned
    as a copy; anything else goes through :func:`~optgrasp.poses.check_pose`, which
    names what is wrong.
    """
    if type(target) is np.ndarray and target.shape == (4, 4) and target.dtype == np.float64:
        if _is_rigid(target.tolist(), tol):
            return target.copy()
    return check_pose(target, name, tol)


def _is_rigid(rows: list[list[float]], tol: float) -> bool:
    """True when the 4x4 ``rows`` are finite, end in [0, 0, 0, 1] and hold a proper
    rotation whose columns are orthonormal within ``tol``."""
    (a, b, c, x), (d, e, f, y), (g, h, i, z), (l0, l1, l2, l3) = rows
    # one sum is finite only when every term is (a sum that overflows is sent to the
    # careful check, which accepts it if it is a pose)
    if not math.isfinite(a + b + c + x + d + e + f + y + g + h + i + z + l0 + l1 + l2 + l3):
        return False
    if max(abs(l0), abs(l1), abs(l2), abs(l3 - 1.0)) > tol:
        return False
    if max(abs(a * a + d * d + g * g - 1.0), abs(b * b + e * e + h * h - 1.0),
           abs(c * c + f * f + i * i - 1.0), abs(a * b + d * e + g * h),
           abs(a * c + d * f + g * i), abs(b * c + e * f + h * i)) > tol:
        return False
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g) > 0.0


class SolverBase:
    """Mixin of the solvers: their inputs checked once and the :class:`IKResult` of a solve,
    with the errors measured by the robot's FK and the thesis cost. Needs ``robot``,
    ``method``, ``settings``, ``position_tolerance`` and ``orientation_tolerance``;
    ``iteration_unit`` scales the reported iterations, ``lost_precision`` explains a
    solution that fails the final check."""

    iteration_unit = 1
    lost_precision = "pose check failed after the solve"

    def _inputs(self, target, seed, weights, validate: bool):
        """(target, seed, weights): checked unless ``validate`` is False, default weights."""

        if validate:
            target = check_target(target)
            if seed is not None:
                seed = self.robot.check_q(seed, "seed")
        return target, seed, weights or DEFAULT_WEIGHTS

    def _result(self, status, q, target, weights, iterations, t0, detail,
                cost: float | None = None) -> IKResult:
        """The result of a solve; ``cost``, when given, is ``thesis_cost(q, weights)``
        computed already, and ``q`` a float64 array of shape ``(nq,)``."""

        if q is None:
            pe = oe = cost = math.inf
        else:
            pe, oe = pose_errors(self.robot.fk_unchecked(np.ascontiguousarray(q, dtype=float)),
                                 target)
            if cost is None:
                cost = float(thesis_cost(q, weights))
            if status is IKStatus.SOLVED and (pe > self.position_tolerance
                                              or oe > self.orientation_tolerance):
                status, detail = IKStatus.NO_CONVERGENCE, self.lost_precision
        return IKResult(status, q, pe, oe, cost, iterations * self.iteration_unit,
                        time.perf_counter() - t0, self.method, detail, self.settings)
