"""Segmentation on the organized cloud's image grid: surfaces split at depth jumps and concave
creases.

The points above the table are cut, in the image, where neighbouring pixels
are not on one surface: a depth discontinuity (the 3-D step between
neighbours is many times the grid's typical spacing), or a concave crease
between two surfaces (the local convexity criterion of LCCP, Stein et al.
2014: the connection of points ``p1, p2`` with normals ``n1, n2`` is convex
when ``(n1 - n2) . (p1 - p2) > 0``; a box standing on another meets it in a
concave crease, the faces of one box meet in convex ones), or, where the
cloud has colour, a colour edge that coincides with a change of surface
orientation. The remaining pixels form 4-connected regions; the cut pixels
go to the nearest region. Normals come from the grid itself (central
differences of box-filtered points), so no neighbour search is needed. The
work is done on every ``step``-th pixel; full-resolution pixels take the
label of their cell.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage


def _planes(a: np.ndarray | list[np.ndarray]) -> list[np.ndarray]:
    """The x, y, z planes (H, W) of an (H, W, 3) grid (or the list of them, as given)."""
    return a if isinstance(a, list) else [a[..., c] for c in range(3)]


def _dot(a: list[np.ndarray], b: list[np.ndarray]) -> np.ndarray:
    """Per-pixel dot products of two 3-vector grids given as planes."""
    s = a[0] * b[0]
    s += a[1] * b[1]
    s += a[2] * b[2]
    return s


def _box_means(points: list[np.ndarray], valid: np.ndarray, size: int) -> list[np.ndarray]:
    """NaN-aware mean of the points (x, y, z planes) over ``size`` x ``size`` windows of the
    grid, one (H, W) float32 plane per coordinate, from one integral image of the points and
    the valid count (channels first: each cumulative sum runs along contiguous rows)."""
    h, w = valid.shape
    r = size // 2
    f = np.zeros((4, h + 2 * r, w + 2 * r))
    for c in range(3):
        f[c, r:r + h, r:r + w] = np.where(valid, points[c], 0.0)
    f[3, r:r + h, r:r + w] = valid
    S = np.zeros((4, h + 2 * r + 1, w + 2 * r + 1))
    np.cumsum(f, axis=1, out=f)
    np.cumsum(f, axis=2, out=S[:, 1:, 1:])
    win = (S[:, size:size + h, size:size + w] - S[:, :h, size:size + w]
           - S[:, size:size + h, :w] + S[:, :h, :w])
    out = []
    with np.errstate(invalid="ignore", divide="ignore"):
        for c in range(3):
            m = (win[c] / win[3]).astype(np.float32)
            m[~valid] = np.nan
            out.append(m)
    return out


def grid_normals(points: np.ndarray, valid: np.ndarray, smooth: int = 5,
                 reach: int = 1) -> np.ndarray:
    """Unit normals (H, W, 3) of an organized grid, pointing toward the camera; NaN where undefined.

    Central differences ``reach`` pixels apart of the points averaged over
    ``smooth`` x ``smooth`` windows. The image axes (right, down) and the view
    direction form a right-handed frame, so ``-(du x dv)`` faces the camera in
    any frame the cloud is expressed in.
    """
    return np.stack(_normals(_planes(points), valid, smooth, reach), axis=-1)


def _normals(points: list[np.ndarray], valid: np.ndarray, smooth: int,
             reach: int) -> list[np.ndarray]:
    """:func:`grid_normals` on and as x, y, z planes."""
    du, dv = [], []
    for ps in _box_means(points, valid, smooth):
        a = np.full_like(ps, np.nan)
        b = np.full_like(ps, np.nan)
        a[:, reach:-reach] = ps[:, 2 * reach:] - ps[:, : -2 * reach]
        b[reach:-reach] = ps[2 * reach:] - ps[: -2 * reach]
        du.append(a)
        dv.append(b)
    n = []
    for c in range(3):  # -(du x dv), component by component
        i, j = (c + 1) % 3, (c + 2) % 3
        n.append(du[j] * dv[i] - du[i] * dv[j])
    with np.errstate(invalid="ignore", divide="ignore"):
        norm = np.sqrt(_dot(n, n))
        for c in n:
            c /= norm
    return n


def _shift_pairs(a: np.ndarray, axis: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Views of ``a`` at (i - k) and (i + k) along ``axis`` for the interior i."""
    n = a.shape[axis]
    lo = [slice(None)] * a.ndim
    hi = [slice(None)] * a.ndim
    lo[axis] = slice(0, n - 2 * k)
    hi[axis] = slice(2 * k, n)
    return a[tuple(lo)], a[tuple(hi)]


def _shifted(planes: list[np.ndarray], axis: int, k: int) -> tuple[list, list]:
    """:func:`_shift_pairs` of each plane: the (i - k) views and the (i + k) views."""
    pairs = [_shift_pairs(a, axis, k) for a in planes]
    return [lo for lo, _ in pairs], [hi for _, hi in pairs]


def _interior(shape: tuple[int, ...], axis: int, k: int) -> tuple[slice, ...]:
    idx = [slice(None)] * len(shape)
    idx[axis] = slice(k, shape[axis] - k)
    return tuple(idx)


def crease_pixels(points: np.ndarray | list[np.ndarray], normals: np.ndarray | list[np.ndarray],
                  reach: int, concave_deg: float) -> np.ndarray:
    """Pixels on a concave crease: the points ``reach`` pixels either side (rows or columns)
    have normals more than ``concave_deg`` apart and a concave connection (LCCP). Points and
    normals are (H, W, 3) grids or lists of their x, y, z planes."""
    P, N = _planes(points), _planes(normals)
    out = np.zeros(P[0].shape, dtype=bool)
    cos_t = np.float32(np.cos(np.radians(concave_deg)))
    for axis in (0, 1):
        p1, p2 = _shifted(P, axis, reach)
        n1, n2 = _shifted(N, axis, reach)
        with np.errstate(invalid="ignore"):
            conv = _dot([a - b for a, b in zip(n1, n2, strict=True)],
                        [a - b for a, b in zip(p1, p2, strict=True)])
            cos = _dot(n1, n2)
            out[_interior(out.shape, axis, reach)] |= (conv < 0) & (cos < cos_t)
    return out


def _jumps_along(points: list[np.ndarray], axis: int, factor: float,
                 floor: float) -> np.ndarray:
    """Steps (between i and i + 1 along ``axis``) that are depth discontinuities.

    A step is a jump when it is longer than ``floor`` and ``factor`` times
    longer than the steps before and after it: a surface seen at a grazing
    angle has long but even steps, an occluding edge one long step between
    short ones. A missing neighbour step counts as short.
    """
    diff = [np.diff(a, axis=axis) for a in points]
    d = _dot(diff, diff)  # squared step lengths
    d = np.where(np.isnan(d), np.inf, d)  # a step to an invalid pixel is a boundary
    pad = [(0, 0), (0, 0)]
    pad[axis] = (1, 1)
    dp = np.pad(np.where(np.isinf(d), 0.0, d), pad, constant_values=0.0)
    n = d.shape[axis]
    before = dp[:n] if axis == 0 else dp[:, :n]
    after = dp[2:] if axis == 0 else dp[:, 2:]
    return (d > floor * floor) & (d > factor * factor * np.maximum(before, after))


def jump_pixels(points: np.ndarray | list[np.ndarray], valid: np.ndarray, factor: float,
                floor: float) -> np.ndarray:
    """Pixels either side of a depth discontinuity to a 4-neighbour (:func:`_jumps_along`);
    ``points`` an (H, W, 3) grid or the list of its x, y, z planes."""
    P = _planes(points)
    out = np.zeros(valid.shape, dtype=bool)
    with np.errstate(invalid="ignore"):
        jr = _jumps_along(P, 0, factor, floor)
        jc = _jumps_along(P, 1, factor, floor)
    jr &= valid[1:] & valid[:-1]
    jc &= valid[:, 1:] & valid[:, :-1]
    out[1:] |= jr
    out[:-1] |= jr
    out[:, 1:] |= jc
    out[:, :-1] |= jc
    return out


def colour_edge_pixels(colors: np.ndarray, normals: np.ndarray | list[np.ndarray],
                       threshold: float, min_turn_deg: float) -> np.ndarray:
    """Pixels where the colour changes sharply (Sobel magnitude of the mean RGB above
    ``threshold``, 0-255 scale) and the surface turns by more than ``min_turn_deg``
    across them: print on one face of a box is not an edge, a crease with a colour change is.
    ``normals`` an (H, W, 3) grid or the list of its x, y, z planes."""
    N = _planes(normals)
    g = colors[..., 0].astype(np.float32)  # the three channels' sum is exact in float32
    g += colors[..., 1]
    g += colors[..., 2]
    g /= np.float32(3.0)
    mag = np.hypot(ndimage.sobel(g, axis=0), ndimage.sobel(g, axis=1)) / 8.0
    turn = np.zeros(g.shape, dtype=bool)
    cos_t = np.float32(np.cos(np.radians(min_turn_deg)))
    for axis in (0, 1):
        n1, n2 = _shifted(N, axis, 2)
        with np.errstate(invalid="ignore"):
            turn[_interior(g.shape, axis, 2)] |= _dot(n1, n2) < cos_t
    return (mag > threshold) & turn


def work_segments(
    points: np.ndarray,
    m: np.ndarray,
    colors: np.ndarray | None = None,
    *,
    step: int = 2,
    smooth: int = 5,
    reach: int = 2,
    concave_deg: float = 20.0,
    jump_factor: float = 4.0,
    jump_floor: float = 0.01,
    colour_threshold: float = 40.0,
    colour_turn_deg: float = 10.0,
) -> tuple[np.ndarray, int]:
    """Label the pixels of ``m`` into surfaces bounded by jumps, concave creases and colour
    edges, on the work grid: ``m`` is the mask of the pixels to segment (those above the
    table) on every ``step``-th row and column of the organized (H, W, 3) grid ``points``
    (any frame). Returns the labels on that work grid (0 outside ``m``) and their count."""
    rows, cols = np.flatnonzero(m.any(axis=1)), np.flatnonzero(m.any(axis=0))
    if rows.size == 0:
        return np.zeros(m.shape, dtype=np.int32), 0
    pad = smooth + reach + 2  # the work is confined to the mask's bounding box and this border
    r0, r1 = max(rows[0] - pad, 0), min(rows[-1] + pad + 1, m.shape[0])
    c0, c1 = max(cols[0] - pad, 0), min(cols[-1] + pad + 1, m.shape[1])
    labels, n = _segment_window(points[r0 * step:r1 * step:step, c0 * step:c1 * step:step],
                                m[r0:r1, c0:c1],
                                None if colors is None else
                                colors[r0 * step:r1 * step:step, c0 * step:c1 * step:step],
                                smooth, reach, concave_deg, jump_factor, jump_floor,
                                colour_threshold, colour_turn_deg)
    work = np.zeros(m.shape, dtype=np.int32)
    work[r0:r1, c0:c1] = labels
    return work, n


def _segment_window(p: np.ndarray, m: np.ndarray, colors: np.ndarray | None, smooth: int,
                    reach: int, concave_deg: float, jump_factor: float, jump_floor: float,
                    colour_threshold: float, colour_turn_deg: float) -> tuple[np.ndarray, int]:
    """Labels of a window of the work grid (see :func:`work_segments`); cut pixels filled in."""
    valid = m & ~np.isnan(p[..., 0])
    pm = [np.where(valid, p[..., c], np.float32(np.nan)).astype(np.float32) for c in range(3)]
    normals = _normals(pm, valid, smooth, 1)
    cut = jump_pixels(pm, valid, jump_factor, jump_floor)
    cut |= crease_pixels(pm, normals, reach, concave_deg)
    if colors is not None:
        cut |= colour_edge_pixels(colors, normals, colour_threshold, colour_turn_deg)
    core = valid & ~cut
    labels, n = ndimage.label(core)
    if n == 0:
        return np.zeros(m.shape, dtype=np.int32), 0
    # cut pixels (and candidates on invalid cells) join the nearest region
    ii, jj = ndimage.distance_transform_edt(labels == 0, return_distances=False,
                                            return_indices=True)
    return np.where(m, labels[ii, jj], 0).astype(np.int32), int(n)
