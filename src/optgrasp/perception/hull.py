"""2-D convex hulls of many points: Qhull on the points that can be vertices.

Before Qhull sees them, the points strictly inside the polygon of the extreme
points along eight directions (x, y and the two diagonals, both ways) are set
aside (the Akl-Toussaint heuristic): none of them can be a vertex of the
hull, and the hull's bounding box, which Qhull scales by, is unchanged. On a
dense footprint that leaves a small fraction of the points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from optgrasp.perception.columns import take_rows

#: below this many points Qhull is as quick as the filter
_MIN_FILTERED = 200


@dataclass(frozen=True)
class Hull2:
    """A 2-D convex hull: ``vertices`` (V, 2) counter-clockwise, ``equations`` (V, 3) of the
    edges' outward half-planes (``a x + b y + c <= 0`` inside), ``area`` and ``perimeter`` in
    the points' units."""

    vertices: np.ndarray
    equations: np.ndarray
    area: float
    perimeter: float


def candidates(points: np.ndarray) -> np.ndarray:
    """The points (M, 2) of ``points`` (N, 2) that may be vertices of their convex hull: all
    but those strictly inside the polygon of the extreme points along eight directions."""
    p = np.asarray(points, dtype=float)
    if p.shape[0] < _MIN_FILTERED:
        return p
    x, y = np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1])
    s, d = x + y, x - y
    # counter-clockwise: +x, +x+y, +y, -x+y, -x, -x-y, -y, +x-y
    corners = p[[int(np.argmax(x)), int(np.argmax(s)), int(np.argmax(y)), int(np.argmin(d)),
                 int(np.argmin(x)), int(np.argmin(s)), int(np.argmin(y)), int(np.argmax(d))]]
    edges = np.roll(corners, -1, axis=0) - corners
    length = np.hypot(edges[:, 0], edges[:, 1])
    span = max(float(np.ptp(x)), float(np.ptp(y)))
    keep = length > 1e-9 * span
    if np.count_nonzero(keep) < 3:
        return p
    # edge k holds a point q strictly inside when ex * qy - ey * qx > limit (left of the edge)
    lines = [(ex, ey, ex * cy - ey * cx + 1e-9 * span * le) for (cx, cy), (ex, ey), le in
             zip(corners[keep].tolist(), edges[keep].tolist(), length[keep].tolist(), strict=True)]
    unsure = np.flatnonzero(_outside_inner_box(x, y, corners, lines))
    ux, uy = x[unsure], y[unsure]
    inside = np.ones(ux.size, dtype=bool)
    for ex, ey, limit in lines:
        inside &= ex * uy - ey * ux > limit
    out = np.ones(p.shape[0], dtype=bool)
    out[unsure[inside]] = False
    return take_rows(p, out)


def _outside_inner_box(x: np.ndarray, y: np.ndarray, corners: np.ndarray,
                       lines: list[tuple[float, float, float]]) -> np.ndarray:
    """The points not strictly inside the largest axis-aligned box the corners' x and y
    allow, when that box lies inside the polygon (all of them otherwise): the points inside
    it are inside the polygon, no vertex of the hull."""
    cx, cy = corners[:, 0], corners[:, 1]
    lo_x, hi_x = cx[[3, 4, 5]].max(), cx[[7, 0, 1]].min()
    lo_y, hi_y = cy[[5, 6, 7]].max(), cy[[1, 2, 3]].min()
    box = [(lo_x, lo_y), (hi_x, lo_y), (hi_x, hi_y), (lo_x, hi_y)]
    if lo_x >= hi_x or lo_y >= hi_y or not all(
            ex * qy - ey * qx > limit for qx, qy in box for ex, ey, limit in lines):
        return np.ones(x.size, dtype=bool)
    return (x <= lo_x) | (x >= hi_x) | (y <= lo_y) | (y >= hi_y)


def convex_hull(points: np.ndarray) -> Hull2:
    """The convex hull of 2-D ``points`` (N, 2); raises QhullError when they span no area."""
    q = candidates(points)
    hull = ConvexHull(q)
    return Hull2(vertices=q[hull.vertices], equations=hull.equations, area=float(hull.volume),
                 perimeter=float(hull.area))


def hull_pixels(eq: np.ndarray, rows: np.ndarray, cols: np.ndarray,
                margin: float) -> np.ndarray:
    """Which pixels of the lattice ``rows`` x ``cols`` (image coordinates) lie in the hull of
    half-plane equations ``eq`` (F, 3; ``a r + b c + e <= 0`` inside) grown by ``margin``:
    (len(rows), len(cols)) booleans, exactly ``a r + b c + e <= margin`` for every edge.

    Row by row, each edge bounds the columns from one side; the few pixels within rounding of
    the tightest bounds are tested against the edges directly.
    """
    a, b, e = eq[:, 0], eq[:, 1], eq[:, 2]
    r = rows.astype(float)[:, None]
    rhs = margin - e - r * a  # (R, F): the edge holds where c * b <= rhs
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = rhs / b
    hi = np.where(b > 0, bound, np.inf).min(axis=1)
    lo = np.where(b < 0, bound, -np.inf).max(axis=1)
    # an edge along the rows (b = 0) holds for the whole row or none of it
    row_ok = np.all((b != 0) | (r * a + e <= margin), axis=1)
    c = cols.astype(float)[None, :]
    inside = row_ok[:, None] & (c >= lo[:, None]) & (c <= hi[:, None])
    tol = 1e-6 * (1.0 + np.abs(c))
    unsure = row_ok[:, None] & ((np.abs(c - lo[:, None]) <= tol) | (np.abs(c - hi[:, None]) <= tol))
    if unsure.any():
        ri, ci = np.nonzero(unsure)
        rv, cv = r[ri, 0], c[0, ci]
        inside[ri, ci] = np.all(rv[:, None] * a + cv[:, None] * b + e <= margin, axis=1)
    return inside
