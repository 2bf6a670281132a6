"""The thesis' joint-magnitude cost ("energy", eq. 4.31), shared by every IK solver.

    eps(q) = alpha * sum_i w_i |q_i - r_i|

with ``alpha = 0.5``, unit weights and the zero posture as reference ``r`` in
the thesis. :class:`CostWeights` adds an optional quadratic pull toward the
seed, ``seed_weight * |q - seed|^2``, used to keep consecutive solutions close.
Joint values are in radians (metres for prismatic joints).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgrasp.errors import InvalidInput

#: The thesis' scale factor of the cost.
THESIS_ALPHA = 0.5


@dataclass(frozen=True)
class CostWeights:
    """Weights of the IK cost.

    ``alpha`` scales the weighted L1 term; ``joint`` gives one weight per joint
    (``None``: all ones); ``reference`` the posture the magnitudes are measured
    from (``None``: the zero posture); ``seed_weight`` (1/rad^2) the quadratic
    pull toward the seed, zero by default.
    """

    alpha: float = THESIS_ALPHA
    joint: tuple[float, ...] | None = None
    reference: tuple[float, ...] | None = None
    seed_weight: float = 0.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.alpha) and self.alpha >= 0.0):
            raise InvalidInput(f"CostWeights.alpha must be finite and >= 0, got {self.alpha!r}")
        if not (np.isfinite(self.seed_weight) and self.seed_weight >= 0.0):
            raise InvalidInput(f"CostWeights.seed_weight must be finite and >= 0, "
                               f"got {self.seed_weight!r}")
        for name in ("joint", "reference"):
            value = getattr(self, name)
            if value is None:
                continue
            arr = np.asarray(value, dtype=float)
            if arr.ndim != 1 or not np.all(np.isfinite(arr)):
                raise InvalidInput(f"CostWeights.{name} must be a finite 1-D sequence, "
                                   f"got {value!r}")
            if name == "joint" and np.any(arr < 0):
                raise InvalidInput(f"CostWeights.joint weights must be >= 0, got {value!r}")
            object.__setattr__(self, name, tuple(float(v) for v in arr))

    def joint_weights(self, nq: int) -> NDArray[np.float64]:
        """Per-joint weights ``alpha * w_i`` as an array of length ``nq``."""
        w = np.ones(nq) if self.joint is None else np.asarray(self.joint, dtype=float)
        if w.shape != (nq,):
            raise InvalidInput(f"CostWeights.joint has {w.size} weights for {nq} joints: "
                               f"{self.joint!r}")
        return self.alpha * w

    def reference_posture(self, nq: int) -> NDArray[np.float64]:
        """Reference posture ``r`` (rad) of length ``nq``."""
        r = np.zeros(nq) if self.reference is None else np.asarray(self.reference, dtype=float)
        if r.shape != (nq,):
            raise InvalidInput(f"CostWeights.reference has {r.size} values for {nq} joints: "
                               f"{self.reference!r}")
        return r


DEFAULT_WEIGHTS = CostWeights()


def thesis_cost(q: ArrayLike, weights: CostWeights | None = None) -> NDArray[np.float64] | float:
    """The thesis' eps = alpha * sum_i w_i |q_i - r_i| for ``q`` of shape ``(..., nq)``.

    Returns a float for one configuration, an array of the leading shape otherwise.
    """
    q = np.asarray(q, dtype=float)
    if q.ndim == 0:
        raise InvalidInput(f"thesis_cost needs a joint vector, got the scalar {q!r}")
    weights = weights or DEFAULT_WEIGHTS
    nq = q.shape[-1]
    val = np.abs(q - weights.reference_posture(nq)) @ weights.joint_weights(nq)
    return float(val) if q.ndim == 1 else val


def total_cost(q: ArrayLike, weights: CostWeights | None = None,
               seed: ArrayLike | None = None) -> NDArray[np.float64] | float:
    """Thesis cost plus ``seed_weight * |q - seed|^2`` (the seed term needs a ``seed``)."""
    weights = weights or DEFAULT_WEIGHTS
    val = thesis_cost(q, weights)
    if seed is not None and weights.seed_weight > 0.0:
        d = np.asarray(q, dtype=float) - np.asarray(seed, dtype=float)
        val = val + weights.seed_weight * np.sum(d * d, axis=-1)
    return val


def smooth_abs(x, mu: float):
    """sqrt(x^2 + mu^2) - mu: a smooth |x| (error below ``mu``), for numpy or CasADi."""
    try:
        import casadi as ca
        if isinstance(x, (ca.SX, ca.MX, ca.DM)):
            return ca.sqrt(x * x + mu * mu) - mu
    except ImportError:  # pragma: no cover - casadi is a hard dependency
        pass
    x = np.asarray(x, dtype=float)
    return np.sqrt(x * x + mu * mu) - mu
