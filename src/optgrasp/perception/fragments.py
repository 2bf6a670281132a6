"""Re-join the pieces of an object that a nearer object cuts in two in the image.

An object partly hidden behind another (or a box with a second one lying
across it) shows up as two footprints of the same height with the hiding
object between them. Two segments are merged when their tops are at the same
height, their union still fits a compact rectangle, and, in the image, the
pixels between them (inside the convex hull of their pixels) belong to other
objects rather than to the table. Needs an organized cloud.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import QhullError, cKDTree

from optgrasp.perception.columns import col_max, col_min
from optgrasp.perception.hull import convex_hull, hull_pixels
from optgrasp.perception.orientation import min_area_rectangle


def find_root(parent: list[int], i: int) -> int:
    """The root of ``i`` in the union-find forest ``parent`` (paths halved on the way)."""
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


def merge_fragments(
    groups: list[np.ndarray],
    grid_shape: tuple[int, int],
    heights: np.ndarray,
    uv: list[np.ndarray],
    object_pixels: np.ndarray,
    table_pixels: np.ndarray,
    *,
    height_tol: float = 0.015,
    min_hidden_fraction: float = 0.7,
    max_area_ratio: float = 4.0,
    max_gap: float = 0.15,
    lows: np.ndarray | None = None,
    middles: np.ndarray | None = None,
    min_thickness: float = 0.015,
    min_gap: float = 0.01,
    touch_step: float = 0.006,
) -> list[np.ndarray]:
    """Merge groups (flat pixel indices) that are pieces of one occluded object.

    ``heights`` are the groups' top heights (m), ``uv`` their points projected
    on the table plane, ``object_pixels`` / ``table_pixels`` flat boolean masks
    of the pixels above the table and on it. With ``lows`` and ``middles`` (the
    groups' 2nd percentile and median heights, m) two pieces are not merged
    when another group has the centre of its footprint inside their union's
    rectangle and stands between them (a row of touching boxes), not on them:
    one lying across them reaches no lower than their top, or has most of its
    points above it and its top at least ``min_thickness`` higher (the face of
    the lower object below it may have joined it). Pieces whose footprints come nearer than
    ``min_gap`` (m) and whose tops differ by ``touch_step`` (m) or more are not
    merged either: two tops that touch with a step between them are two objects.
    """
    n = len(groups)
    if n < 2:
        return groups
    H, W = grid_shape
    owner = _Owners(groups, H * W)
    uv = [p[:: max(1, len(p) // 1500)] for p in uv]
    rects = _LazyRectangles(uv)
    parent = list(range(n))
    for i in range(n):
        for j in range(i + 1, n):
            if abs(heights[i] - heights[j]) > height_tol:
                continue
            ci, cj = rects[i].centre, rects[j].centre
            reach = (rects[i].length + rects[j].length) / 2 + max_gap
            if np.linalg.norm(ci - cj) > reach:
                continue
            if abs(heights[i] - heights[j]) >= touch_step and \
                    _footprint_gap(uv[i], uv[j]) < min_gap:
                continue
            union = min_area_rectangle(np.concatenate([uv[i], uv[j]]))
            if union.area > max_area_ratio * (rects[i].area + rects[j].area):
                continue
            if lows is not None and middles is not None and _stands_between(
                    union, rects, (heights, lows, middles), i, j, height_tol, min_thickness):
                continue
            hidden = _hidden_fraction(groups[i], groups[j], i, j, W, owner, object_pixels,
                                      table_pixels)
            if hidden >= min_hidden_fraction:
                parent[find_root(parent, j)] = find_root(parent, i)
    roots: dict[int, list[np.ndarray]] = {}
    for k in range(n):
        roots.setdefault(find_root(parent, k), []).append(groups[k])
    merged = [np.sort(np.concatenate(v)) if len(v) > 1 else v[0] for v in roots.values()]
    merged.sort(key=lambda g: -g.size)
    return merged


class _Owners:
    """The group index of each pixel (-1 for none), made when first asked for."""

    def __init__(self, groups: list[np.ndarray], size: int):
        self.groups, self.size = groups, size
        self.owner: np.ndarray | None = None

    def __getitem__(self, idx: np.ndarray) -> np.ndarray:
        if self.owner is None:
            self.owner = np.full(self.size, -1, dtype=np.int32)
            for k, g in enumerate(self.groups):
                self.owner[g] = k
        return self.owner[idx]


class _LazyRectangles:
    """The minimum-area rectangles of footprints, computed when first asked for."""

    def __init__(self, uv: list[np.ndarray]):
        self.uv = uv
        self.done: dict[int, object] = {}

    def __getitem__(self, k: int):
        if k not in self.done:
            self.done[k] = min_area_rectangle(self.uv[k])
        return self.done[k]


def _footprint_gap(a: np.ndarray, b: np.ndarray) -> float:
    """Smallest distance (m) between the points ``a`` and ``b`` (plane coordinates)."""
    d, _ = cKDTree(a).query(b, k=1)
    return float(d.min())


def _inside_rectangle(rect, uv: np.ndarray, shrink: float = 0.01) -> np.ndarray:
    """Whether each point ``uv`` (M, 2) lies inside ``rect`` shrunk by ``shrink`` (m)."""
    c, s = np.cos(rect.angle), np.sin(rect.angle)
    half = np.array([rect.length, rect.width]) / 2 - shrink
    if np.any(half <= 0):
        return np.zeros(uv.shape[0], dtype=bool)
    local = (uv - rect.centre) @ np.array([[c, s], [-s, c]]).T
    return np.all(np.abs(local) <= half, axis=1)


def _stands_between(union, rects, profile, i: int, j: int, tol: float,
                    min_thickness: float) -> bool:
    """Whether a group other than i and j stands between them: the centre of its footprint
    rectangle (``rects[k]``) is inside the rectangle ``union`` shrunk by 1 cm and it does not
    lie on them (see :func:`merge_fragments`; ``profile`` = tops, lows, medians, m)."""
    tops, lows, middles = profile
    top = min(tops[i], tops[j])
    for k in range(len(tops)):
        if k in (i, j) or lows[k] >= top - tol:
            continue
        if middles[k] >= top - tol and tops[k] >= top + min_thickness:
            continue
        if _inside_rectangle(union, rects[k].centre[None])[0]:
            return True
    return False


def _hidden_fraction(a: np.ndarray, b: np.ndarray, ia: int, ib: int, W: int, owner: _Owners,
                     object_pixels: np.ndarray, table_pixels: np.ndarray) -> float:
    """Share of object (not table) pixels among those between segments a and b in the image."""
    idx = np.concatenate([a[:: max(1, a.size // 1500)], b[:: max(1, b.size // 1500)]])
    rc = np.stack([idx // W, idx % W], axis=1).astype(float)
    try:
        eq = convex_hull(rc).equations
    except QhullError:
        return 0.0
    r0, c0 = col_min(rc).astype(int)
    r1, c1 = col_max(rc).astype(int)
    rr, cc = np.mgrid[r0:r1 + 1:2, c0:c1 + 1:2]
    flat = (rr * W + cc)[hull_pixels(eq, rr[:, 0], cc[0], 0.5)]
    own = owner[flat]
    gap = flat[(own != ia) & (own != ib)]
    other = int(np.count_nonzero(object_pixels[gap]))
    table = int(np.count_nonzero(table_pixels[gap]))
    if 4 * other < 0.1 * min(a.size, b.size):
        return 0.0
    return other / (other + table)
