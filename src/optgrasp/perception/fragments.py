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
from scipy.spatial import ConvexHull, QhullError

from optgrasp.perception.orientation import min_area_rectangle


def _find(parent: list[int], i: int) -> int:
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
    max_area_ratio: float = 2.0,
    max_gap: float = 0.15,
) -> list[np.ndarray]:
    """Merge groups (flat pixel indices) that are pieces of one occluded object.

    ``heights`` are the groups' top heights (m), ``uv`` their points projected
    on the table plane, ``object_pixels`` / ``table_pixels`` flat boolean masks
    of the pixels above the table and on it.
    """
    n = len(groups)
    if n < 2:
        return groups
    H, W = grid_shape
    owner = np.full(H * W, -1, dtype=np.int64)
    for k, g in enumerate(groups):
        owner[g] = k
    uv = [p[:: max(1, len(p) // 1500)] for p in uv]
    rects = [min_area_rectangle(p) for p in uv]
    parent = list(range(n))
    for i in range(n):
        for j in range(i + 1, n):
            if abs(heights[i] - heights[j]) > height_tol:
                continue
            ci, cj = rects[i].centre, rects[j].centre
            reach = (rects[i].length + rects[j].length) / 2 + max_gap
            if np.linalg.norm(ci - cj) > reach:
                continue
            union = min_area_rectangle(np.concatenate([uv[i], uv[j]]))
            if union.area > max_area_ratio * (rects[i].area + rects[j].area):
                continue
            hidden = _hidden_fraction(groups[i], groups[j], i, j, W, owner, object_pixels,
                                      table_pixels)
            if hidden >= min_hidden_fraction:
                parent[_find(parent, j)] = _find(parent, i)
    roots: dict[int, list[np.ndarray]] = {}
    for k in range(n):
        roots.setdefault(_find(parent, k), []).append(groups[k])
    merged = [np.sort(np.concatenate(v)) if len(v) > 1 else v[0] for v in roots.values()]
    merged.sort(key=lambda g: -g.size)
    return merged


def _hidden_fraction(a: np.ndarray, b: np.ndarray, ia: int, ib: int, W: int, owner: np.ndarray,
                     object_pixels: np.ndarray, table_pixels: np.ndarray) -> float:
    """Share of object (not table) pixels among those between segments a and b in the image."""
    idx = np.concatenate([a[:: max(1, a.size // 1500)], b[:: max(1, b.size // 1500)]])
    rc = np.stack([idx // W, idx % W], axis=1).astype(float)
    try:
        eq = ConvexHull(rc).equations
    except QhullError:
        return 0.0
    r0, c0 = rc.min(axis=0).astype(int)
    r1, c1 = rc.max(axis=0).astype(int)
    rr, cc = np.mgrid[r0:r1 + 1:2, c0:c1 + 1:2]
    inside = (rr[..., None] * eq[:, 0] + cc[..., None] * eq[:, 1] + eq[:, 2] <= 0.5).all(axis=-1)
    flat = (rr * W + cc)[inside]
    own = owner[flat]
    gap = flat[(own != ia) & (own != ib)]
    other = int(np.count_nonzero(object_pixels[gap]))
    table = int(np.count_nonzero(table_pixels[gap]))
    if 4 * other < 0.1 * min(a.size, b.size):
        return 0.0
    return other / (other + table)
