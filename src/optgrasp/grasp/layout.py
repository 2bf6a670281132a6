"""The grasp NLP's decision vector: its named parts and units.

``x = (q, q_pre, q_lift, psi, alpha, s/0.1, h/0.1)``: the grasp, pre-grasp and lift
configurations (rad) and the grasp parameters theta = (psi, alpha, s, h) (rad, rad, and
decimetres, so that every variable has a similar scale).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from optgrasp.errors import InvalidInput

#: Scale of the length parameters s and h inside x (m per unit).
LENGTH_SCALE = 0.1
N_THETA = 4
#: x's units per SI unit of theta = (psi, alpha, s, h): rad, rad, dm, dm.
THETA_SCALE = np.array([1.0, 1.0, 1.0 / LENGTH_SCALE, 1.0 / LENGTH_SCALE])


@dataclass(frozen=True)
class Decision:
    """The decision vector unpacked: grasp, pre-grasp and lift configurations (rad) and
    ``theta`` = (psi, alpha, s, h) in SI units (rad, rad, m, m)."""

    q: NDArray[np.float64]
    q_pre: NDArray[np.float64]
    q_lift: NDArray[np.float64]
    theta: NDArray[np.float64]


@dataclass(frozen=True)
class Layout:
    """Where each named part of the decision vector ``x`` lives, for an arm of ``n`` joints.

    ``x = (q, q_pre, q_lift, psi, alpha, s/0.1, h/0.1)``; the slices index numpy arrays
    and CasADi symbols alike.
    """

    n: int

    @property
    def size(self) -> int:
        return 3 * self.n + N_THETA

    @property
    def q(self) -> slice:
        return slice(0, self.n)

    @property
    def q_pre(self) -> slice:
        return slice(self.n, 2 * self.n)

    @property
    def q_lift(self) -> slice:
        return slice(2 * self.n, 3 * self.n)

    @property
    def joints(self) -> slice:
        """All three configurations."""
        return slice(0, 3 * self.n)

    @property
    def theta(self) -> slice:
        return slice(3 * self.n, 3 * self.n + N_THETA)

    @property
    def psi(self) -> int:
        return 3 * self.n

    @property
    def alpha(self) -> int:
        return 3 * self.n + 1

    @property
    def s(self) -> int:
        return 3 * self.n + 2

    @property
    def h(self) -> int:
        return 3 * self.n + 3

    def pack(self, q, q_pre, q_lift, theta) -> NDArray[np.float64]:
        """``x`` from the configurations (rad) and ``theta`` in SI units."""
        parts = [np.asarray(v, dtype=float).reshape(-1) for v in (q, q_pre, q_lift)]
        th = np.asarray(theta, dtype=float).reshape(-1)
        if any(v.size != self.n for v in parts) or th.size != N_THETA:
            raise InvalidInput(f"Layout.pack needs three configurations of {self.n} joints and "
                               f"{N_THETA} grasp parameters, got sizes "
                               f"{[v.size for v in parts] + [th.size]}")
        return np.concatenate(parts + [th * THETA_SCALE])

    def pack_bounds(self, q_bound, theta_bound) -> NDArray[np.float64]:
        """A bound on ``x``: ``q_bound`` (rad) on each of the three configurations and
        ``theta_bound`` (SI units) on theta."""
        return self.pack(q_bound, q_bound, q_bound, theta_bound)

    def unpack(self, x: NDArray) -> Decision:
        """The named parts of ``x`` (copies; theta in SI units)."""
        x = np.asarray(x, dtype=float)
        if x.shape != (self.size,):
            raise InvalidInput(f"decision vector must have shape ({self.size},), got {x.shape}")
        return Decision(x[self.q].copy(), x[self.q_pre].copy(), x[self.q_lift].copy(),
                        x[self.theta] / THETA_SCALE)
