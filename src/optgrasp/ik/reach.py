"""A cheap, conservative reachability test: the reach sphere of a serial chain.

The tool position ``P_0 J_0 P_1 ... P_n`` lies within ``sum |t_i|`` (plus the
stroke of prismatic joints) of the first joint's origin, whatever ``q``: a
target farther away cannot be reached, and no reachable target is rejected.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgrasp.chain import PRISMATIC, SerialChain


@dataclass(frozen=True)
class ReachSphere:
    """Centre (base frame, m) and radius (m) bounding every reachable tool position."""

    centre: NDArray[np.float64]
    radius: float

    @classmethod
    def from_chain(cls, chain: SerialChain, stroke: ArrayLike | None = None) -> ReachSphere:
        """Sphere of ``chain``; ``stroke`` bounds |q| of the prismatic joints (m)."""
        radius = float(sum(np.linalg.norm(P[:3, 3]) for P in chain.placements[1:]))
        if stroke is not None:
            stroke = np.asarray(stroke, dtype=float)
            radius += float(sum(abs(stroke[i]) for i, k in enumerate(chain.kinds)
                                if k == PRISMATIC))
        return cls(chain.placements[0][:3, 3].copy(), radius * (1.0 + 1e-9) + 1e-12)

    def contains(self, point: ArrayLike) -> bool:
        """False only for a position (base frame, m) that no configuration reaches."""
        d = np.asarray(point, dtype=float) - self.centre
        return bool(d @ d <= self.radius * self.radius)
