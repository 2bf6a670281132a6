"""Colours of the viewer: cost and height colour maps, RGB packing for meshcat."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Low cost (best) -> high cost (worst): green, yellow, red.
COST_MAP = np.array([[0.10, 0.75, 0.25], [0.95, 0.85, 0.15], [0.90, 0.15, 0.10]])
#: Candidates without a finite cost (infeasible).
NO_COST = (0.55, 0.55, 0.55)
#: Low -> high: slate, grey-blue, light sand, for clouds without colours.
HEIGHT_MAP = np.array([[0.25, 0.33, 0.50], [0.52, 0.62, 0.70], [0.88, 0.86, 0.78]])
#: Detected objects, one colour each in turn.
OBJECT_PALETTE = (
    (0.20, 0.55, 0.95), (0.85, 0.25, 0.65), (0.30, 0.80, 0.75),
    (0.60, 0.40, 0.90), (0.95, 0.60, 0.20), (0.45, 0.75, 0.30),
)
CHOSEN = (0.10, 0.85, 0.30)
TABLE = (0.78, 0.66, 0.50)


def hex_color(rgb: Sequence[float]) -> int:
    """``(r, g, b)`` in [0, 1] as the 0xRRGGBB integer meshcat materials take."""
    r, g, b = (int(round(255 * min(max(float(c), 0.0), 1.0))) for c in rgb[:3])
    return (r << 16) | (g << 8) | b


def ramp(values: ArrayLike, anchors: NDArray[np.float64]) -> NDArray[np.float64]:
    """Map ``values`` in [0, 1] (clipped) linearly through ``anchors`` (K, 3): (N, 3) RGB."""
    v = np.clip(np.asarray(values, dtype=float), 0.0, 1.0) * (len(anchors) - 1)
    i = np.minimum(v.astype(int), len(anchors) - 2)
    f = (v - i)[..., None]
    return (1 - f) * anchors[i] + f * anchors[i + 1]


def cost_colors(costs: ArrayLike) -> NDArray[np.float64]:
    """RGB (N, 3) for grasp costs: the lowest finite cost green, the highest red,
    non-finite costs grey. Equal costs are all green."""
    c = np.asarray(costs, dtype=float).reshape(-1)
    out = np.tile(np.asarray(NO_COST), (c.size, 1))
    finite = np.isfinite(c)
    if finite.any():
        lo, hi = c[finite].min(), c[finite].max()
        span = hi - lo
        t = (c[finite] - lo) / span if span > 0 else np.zeros(int(finite.sum()))
        out[finite] = ramp(t, COST_MAP)
    return out


def height_colors(z: ArrayLike) -> NDArray[np.float32]:
    """RGB (N, 3) float32 by height ``z`` (m), scaled between the 2nd and 98th percentile."""
    z = np.asarray(z, dtype=float)
    if z.size == 0:
        return np.zeros((0, 3), dtype=np.float32)
    lo, hi = np.percentile(z, [2, 98])
    t = (z - lo) / (hi - lo) if hi > lo else np.zeros_like(z)
    return ramp(t, HEIGHT_MAP).astype(np.float32)
