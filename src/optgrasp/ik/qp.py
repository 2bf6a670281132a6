"""Differential IK: joint steps from a QP (proxsuite through qpsolvers), any serial arm.

Each step solves

    min_dq  |J dq - gain * e|^2 + damping |dq - dq_cost|^2
    s.t.    lower - q <= dq <= upper - q,   |dq_i| <= max_step

with ``e`` the 6-D pose error (position in m, rotation vector in rad, base
axes), ``J`` the tool Jacobian of ``robot.jacobian`` and ``dq_cost`` a step of
``cost_step`` rad down the smoothed thesis cost, fading out near the target.
:meth:`QpIK.step` is one control cycle; :meth:`QpIK.solve` iterates to the tolerances.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import ArrayLike, NDArray
from qpsolvers import solve_qp

from optgrasp.errors import InvalidInput
from optgrasp.ik.cost import DEFAULT_WEIGHTS, CostWeights
from optgrasp.ik.reach import ReachSphere
from optgrasp.ik.result import (
    ORIENTATION_TOLERANCE,
    POSITION_TOLERANCE,
    IKResult,
    IKStatus,
    SolverBase,
    check_target,
)
from optgrasp.poses import pose_error

#: pose errors (m, rad) below which the cost step fades out, so the iteration settles on the
#: target; and the joint offset (rad) over which the thesis cost's |q| slope is smoothed
#: (tanh) near its reference posture. Tuned on the IK benchmark's targets.
COST_FADE_POSITION = 0.01
COST_FADE_ROTATION = 0.1
COST_SMOOTHING = 0.05

class QpIK(SolverBase):
    """QP differential IK for ``robot``; targets are 4x4 tool poses in the base frame.

    ``damping`` (dimensionless, on |dq|^2), ``gain`` (0-1, fraction of the pose
    error corrected per step), ``max_step`` (rad per step), ``max_position_error``
    (m) and ``max_rotation_error`` (rad) clamp the error used per step, ``cost_step``
    (rad, the preferred step down the thesis cost), ``max_iterations`` per solve,
    ``solver`` the qpsolvers backend name.
    """

    method = "qp"

    def __init__(self, robot, damping: float = 1e-4, gain: float = 1.0, max_step: float = 0.5,
                 max_position_error: float = 0.05, max_rotation_error: float = 0.3,
                 cost_step: float = 0.05, max_iterations: int = 100, solver: str = "proxqp",
                 position_tolerance: float = POSITION_TOLERANCE,
                 orientation_tolerance: float = ORIENTATION_TOLERANCE) -> None:
        for name, v in (("damping", damping), ("max_step", max_step), ("cost_step", cost_step)):
            if not (np.isfinite(v) and v >= 0):
                raise InvalidInput(f"{name} must be finite and >= 0, got {v!r}")
        if not 0.0 < gain <= 1.0:
            raise InvalidInput(f"gain must be in (0, 1], got {gain!r}")
        if int(max_iterations) != max_iterations or max_iterations < 1:
            raise InvalidInput(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
        self.robot = robot
        self.damping, self.gain, self.max_step = float(damping), float(gain), float(max_step)
        self.cost_step, self.max_iterations, self.solver = cost_step, int(max_iterations), solver
        self.max_position_error = float(max_position_error)
        self.max_rotation_error = float(max_rotation_error)
        self.position_tolerance = position_tolerance
        self.orientation_tolerance = orientation_tolerance
        self.n = robot.nq
        self.lo = np.array(robot.lower, dtype=float)
        self.hi = np.array(robot.upper, dtype=float)
        self.reach = ReachSphere.from_chain(robot.chain)
        self._eye = np.eye(self.n)
        self._qp_options = {"eps_abs": 1e-10, "eps_rel": 0.0} if solver == "proxqp" else {}
        self.settings = {"damping": damping, "gain": gain, "max_step": max_step,
                         "max_position_error": max_position_error,
                         "max_rotation_error": max_rotation_error,
                         "cost_step": cost_step, "max_iterations": self.max_iterations,
                         "solver": solver}

    def pose_error(self, q: NDArray[np.float64], target: NDArray[np.float64]) -> NDArray:
        """6-D error (target minus current, base axes): :func:`optgrasp.poses.pose_error`."""
        return pose_error(self.robot.fk(q), target)

    def step(self, q: ArrayLike, target: ArrayLike, weights: CostWeights | None = None,
             *, validate: bool = True) -> NDArray[np.float64]:
        """One joint step ``dq`` (rad) toward ``target`` from ``q``; ``q + dq`` is in the limits."""
        if validate:
            q = self.robot.check_q(q)
            target = check_target(target)
        return self._step(q, target, self.pose_error(q, target), weights or DEFAULT_WEIGHTS)

    def _step(self, q, target, e, weights) -> NDArray[np.float64]:
        J = self.robot.jacobian(q)
        H = J.T @ J + self.damping * self._eye
        e = e.copy()
        for part, limit in ((slice(0, 3), self.max_position_error),
                            (slice(3, 6), self.max_rotation_error)):
            norm = math.sqrt(e[part] @ e[part])
            if norm > limit:            # far away: a bounded step along the error
                e[part] *= limit / norm
        c = -self.gain * (J.T @ e)
        if self.cost_step > 0.0:
            # preferred step down the (smoothed) thesis cost, fading near the target so the
            # iteration settles; the damping term carries it into the null space
            fade = min(1.0, math.sqrt(e[:3] @ e[:3]) / COST_FADE_POSITION
                       + math.sqrt(e[3:] @ e[3:]) / COST_FADE_ROTATION)
            slope = weights.joint_weights(self.n) * np.tanh(
                (q - weights.reference_posture(self.n)) / COST_SMOOTHING)
            c += self.damping * self.cost_step * fade * slope / max(slope.max(initial=0), 1e-12)
        lb = np.maximum(self.lo - q, -self.max_step)
        ub = np.minimum(self.hi - q, self.max_step)
        dq = solve_qp(H, c, lb=lb, ub=ub, solver=self.solver, **self._qp_options)
        if dq is None:                      # the box always contains 0: keep still
            return np.zeros(self.n)
        return np.clip(dq, lb, ub)

    def solve(self, target: ArrayLike, seed: ArrayLike | None = None,
              weights: CostWeights | None = None, *, validate: bool = True) -> IKResult:
        """Iterate steps from ``seed`` (default mid-limits) until the pose tolerances are met."""
        t0 = time.perf_counter()
        target, seed, weights = self._inputs(target, seed, weights, validate)
        if not self.reach.contains(target[:3, 3]):
            return self._result(IKStatus.UNREACHABLE, None, target, weights, 0, t0,
                                "target position outside the reach sphere")
        q = np.clip(0.5 * (self.lo + self.hi) if seed is None else seed, self.lo, self.hi)
        e = self.pose_error(q, target)
        for it in range(1, self.max_iterations + 1):
            q = np.clip(q + self._step(q, target, e, weights), self.lo, self.hi)
            e = self.pose_error(q, target)
            if (math.sqrt(e[:3] @ e[:3]) < 0.5 * self.position_tolerance
                    and math.sqrt(e[3:] @ e[3:]) < 0.5 * self.orientation_tolerance):
                return self._result(IKStatus.SOLVED, q, target, weights, it, t0, "")
        return self._result(IKStatus.NO_CONVERGENCE, q, target, weights, self.max_iterations,
                            t0, f"pose not met in {self.max_iterations} steps")
