"""Relations between segments on the table plane: one object seen as several surfaces, objects
on objects.

An image-grid segmentation cuts an object where it occludes itself (the
front rim of a bowl hides part of its inside: the inner wall is a separate
surface behind a depth jump) and where it turns at a grazing angle. Such a
piece lies over the footprint of the rest of its object and reaches below
that object's top. An object standing on another also lies over the other's
footprint, but its lowest points are at the other's top: that is the
support relation, and its box starts there.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import QhullError

from optgrasp.perception.columns import col_max, col_min
from optgrasp.perception.fragments import find_root
from optgrasp.perception.hull import convex_hull

_MAX_HULL_POINTS = 1500


def hull_equations(uv: np.ndarray) -> np.ndarray | None:
    """Half-plane equations (F, 3) of the 2-D convex hull of ``uv``, or None if degenerate."""
    q = uv[:: max(1, uv.shape[0] // _MAX_HULL_POINTS)]
    if q.shape[0] < 3:
        return None
    try:
        return convex_hull(q).equations
    except QhullError:
        return None


def inside_share(uv: np.ndarray, eq: np.ndarray | None, margin: float) -> float:
    """Share of the points ``uv`` (M, 2) inside the hull ``eq`` grown by ``margin`` (m)."""
    if eq is None or uv.shape[0] == 0:
        return 0.0
    q = uv[:: max(1, uv.shape[0] // _MAX_HULL_POINTS)]
    return float(np.mean(np.all(q @ eq[:, :2].T + eq[:, 2] <= margin, axis=1)))


class Layout:
    """Footprints and height ranges of segments above the table (plane coordinates, metres).

    ``low``/``top`` are the 2nd / 98th percentiles of each segment's heights
    above the table; the footprints' hulls are computed when first needed.
    """

    def __init__(self, uv: list[np.ndarray], heights: list[np.ndarray]):
        self.uv = uv
        thin = [h[:: max(1, h.size // 2000)] for h in heights]  # percentiles need no more
        self.low, self.top = percentiles(thin, (2.0, 98.0))
        self._hulls: dict[int, np.ndarray | None] = {}
        self.sizes = np.array([u.shape[0] for u in uv])
        self.boxes = np.array([np.concatenate([col_min(u), col_max(u)]) if u.size
                               else [np.inf, np.inf, -np.inf, -np.inf] for u in uv])
        self._box_list = self.boxes.tolist()  # Python floats: the pairwise tests are scalar

    def hull(self, b: int) -> np.ndarray | None:
        """Half-plane equations of segment ``b``'s footprint hull (:func:`hull_equations`)."""
        if b not in self._hulls:
            self._hulls[b] = hull_equations(self.uv[b])
        return self._hulls[b]

    @property
    def hulls(self) -> list[np.ndarray | None]:
        return [self.hull(b) for b in range(len(self.uv))]

    def over(self, a: int, b: int, margin: float) -> float:
        """Share of segment ``a``'s footprint over segment ``b``'s."""
        ba, bb = self._box_list[a], self._box_list[b]
        if ba[0] > bb[2] + margin or ba[1] > bb[3] + margin or ba[2] < bb[0] - margin \
                or ba[3] < bb[1] - margin:
            return 0.0  # the bounding boxes do not even meet
        return inside_share(self.uv[a], self.hull(b), margin)


def percentiles(values: list[np.ndarray], q: float | tuple[float, ...]) -> np.ndarray:
    """The ``q``-th percentile (linear interpolation, as numpy's default) of each array: shape
    (len(values),), or (len(q), len(values)) for a tuple of percentiles. Each array is
    partitioned once at all the ranks asked for."""
    qs = (q,) if np.isscalar(q) else tuple(q)
    out = np.empty((len(qs), len(values)))
    for j, v in enumerate(values):
        if v.size == 0:
            raise ValueError("percentiles of an empty array")
        pos = [(v.size - 1) * x / 100.0 for x in qs]
        lo = [int(np.floor(x)) for x in pos]
        hi = [min(k + 1, v.size - 1) for k in lo]
        part = np.partition(np.asarray(v, dtype=float), sorted(set(lo + hi)))
        for i, (x, k, m) in enumerate(zip(pos, lo, hi, strict=True)):
            frac = x - k
            out[i, j] = part[k] * (1 - frac) + part[m] * frac
    return out[0] if np.isscalar(q) else out


def nested_pieces(layout: Layout, *, margin: float = 0.01, min_over: float = 0.8,
                  rest_gap: float = 0.02, below_gap: float = 0.01) -> list[int]:
    """For each segment, the segment it is a piece of (itself if none).

    Segment ``a`` is a piece of a larger segment ``b`` when at least
    ``min_over`` of its footprint lies over ``b``'s (grown by ``margin``) and
    it reaches more than ``rest_gap`` below ``b``'s top: it does not rest on
    ``b``, it is another surface of the same object; unless it lies below ``b``
    (its top not ``below_gap`` above ``b``'s lowest points): then ``b`` stands on it
    and overhangs it (a box lying across a smaller one hides the smaller one's top, and
    the face seen below it is the smaller box's).
    """
    n = len(layout.uv)
    parent = list(range(n))
    order = np.argsort(-layout.sizes, kind="stable")
    for ia, a in enumerate(order):
        for b in order[:ia]:
            if layout.low[a] < layout.top[b] - rest_gap \
                    and layout.top[a] > layout.low[b] + below_gap \
                    and layout.over(a, b, margin) >= min_over:
                parent[a] = find_root(parent, b)
                break
    return [find_root(parent, k) for k in range(n)]




def supports(layout: Layout, *, margin: float = 0.01, min_over: float = 0.8,
             rest_gap: float = 0.02) -> list[int | None]:
    """For each object, the index of the object it stands on, or None (it stands on the table).

    ``a`` stands on ``b`` when at least ``min_over`` of ``a``'s footprint lies
    over ``b``'s (grown by ``margin``) and ``a``'s lowest points are within
    ``rest_gap`` of ``b``'s top (not below it by more; a gap above it is
    occlusion of ``a``'s bottom by ``b``). Among several, the highest top.
    """
    out: list[int | None] = []
    for a in range(len(layout.uv)):
        best = None
        for b in range(len(layout.uv)):
            if b == a or layout.low[a] < layout.top[b] - rest_gap or layout.top[b] < rest_gap:
                continue
            if layout.over(a, b, margin) >= min_over and (best is None
                                                          or layout.top[b] > layout.top[best]):
                best = b
        out.append(best)
    return out
