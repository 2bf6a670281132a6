"""Containers: the surfaces of a bowl, a pot or a cup seen round its open inside.

From above, the camera sees into an open container: its inner floor (lower
than the candidates above the table, or the table height itself) appears in
the image as a hole in the object pixels, ringed by the container's front
outer wall and its inner back wall. The image-grid segmentation cuts that
ring in two at the front rim (a depth jump: the rim hides part of the inside)
and the footprint grid sees only a thin circle. Convex objects cannot make
such a hole: the union of two convex silhouettes has none, so an enclosed
hole whose pixels are seen (valid, low) is looked through, into one object.
The surfaces round it whose tops agree (the rim is at one height) and those
inside it are one object.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from optgrasp.perception.fragments import find_root

_EIGHT = np.ones((3, 3), dtype=bool)


def container_roots(labels: np.ndarray, low: np.ndarray, tops: np.ndarray, *,
                    bridge: int = 2, min_seen: float = 0.5, min_contact: float = 0.1,
                    rim_tol: float = 0.02, inside: float = 0.8) -> list[int]:
    """For each piece, the piece it is joined to as one container (itself if none).

    ``labels`` (h, w) holds piece index + 1 on the image work grid (0: not an
    object pixel), ``low`` (h, w) the pixels seen below the object pixels (at
    or under the candidate margin), ``tops`` each piece's top height (m). A
    hole is a 4-connected region of non-object pixels enclosed by object pixels,
    of at least ``min_hole`` pixels, ``min_seen`` of them ``low``. Its walls are the
    pieces holding at least ``min_contact`` of the object pixels within two pixels
    round it (and the hole's islands); when there are two or more and their tops are within
    ``rim_tol`` (m), they are joined with the pieces that have ``inside`` of their
    pixels in the hole's islands.
    """
    n = tops.size
    parent = list(range(n))
    rows, cols = np.flatnonzero((labels > 0).any(axis=1)), np.flatnonzero((labels > 0).any(axis=0))
    if rows.size == 0:
        return parent
    pad = 2 * bridge + 3  # the work is confined to the object pixels' bounding box and this
    win = (slice(max(rows[0] - pad, 0), rows[-1] + pad + 1),
           slice(max(cols[0] - pad, 0), cols[-1] + pad + 1))
    labels, low = labels[win], low[win]
    mask = labels > 0
    # a wall broken by a gap of a few pixels (lost at the rim's depth edges) still encloses
    closed = ndimage.binary_closing(mask, _EIGHT, iterations=bridge) | mask
    holes = _enclosed(~closed)
    if not holes.any():
        return parent
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    for h, box in enumerate(ndimage.find_objects(holes), start=1):
        if box is None:
            continue
        box = tuple(slice(max(sl.start - pad, 0), sl.stop + pad) for sl in box)
        hole = holes[box] == h
        if low[box][hole].mean() < min_seen or not ndimage.binary_erosion(
                hole, _EIGHT, iterations=bridge + 1).any():
            continue
        lab = labels[box]
        region = hole | (_enclosed(~hole) > 0)  # the hole with its islands
        ring = ndimage.binary_dilation(region, _EIGHT, iterations=bridge + 1) & ~region & (lab > 0)
        contact = np.bincount(lab[ring], minlength=n + 1)[1:]
        walls = np.flatnonzero(contact >= min_contact * max(ring.sum(), 1))
        if walls.size < 2 or np.ptp(tops[walls]) > rim_tol:
            continue
        within = np.bincount(lab[region & (lab > 0)], minlength=n + 1)[1:]
        inner = np.flatnonzero(within >= inside * np.maximum(sizes[1:], 1))
        members = np.union1d(walls, inner)
        root = find_root(parent, int(members[0]))
        for m in members[1:]:
            parent[find_root(parent, int(m))] = root
    return [find_root(parent, i) for i in range(n)]


def _enclosed(free: np.ndarray) -> np.ndarray:
    """Labels (1, 2, ...) of the 4-connected regions of ``free`` that do not touch the
    border of the array, 0 elsewhere."""
    lab, n = ndimage.label(free)
    if n == 0:
        return lab
    edge = np.zeros(n + 1, dtype=bool)
    for side in (lab[0], lab[-1], lab[:, 0], lab[:, -1]):
        edge[side] = True
    keep = ~edge
    keep[0] = False
    new = np.zeros(n + 1, dtype=np.int64)
    new[keep] = np.arange(1, int(keep.sum()) + 1)
    return new[lab]


def image_neighbours(labels: np.ndarray, reach: int = 2) -> set[tuple[int, int]]:
    """Pairs (a, b), a < b, of pieces (``labels`` = index + 1 on the work grid, 0 none) whose
    pixels come within ``reach`` pixels of each other along a row or a column."""
    rows, cols = np.flatnonzero((labels > 0).any(axis=1)), np.flatnonzero((labels > 0).any(axis=0))
    if rows.size == 0:
        return set()
    labels = labels[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1]
    span = np.int64(labels.max()) + 1
    pairs = []
    for d in range(1, reach + 1):
        for a, b in ((labels[d:], labels[:-d]), (labels[:, d:], labels[:, :-d])):
            x = (a != b) & (a > 0) & (b > 0)
            lo, hi = np.minimum(a[x], b[x]), np.maximum(a[x], b[x])
            pairs.append(lo.astype(np.int64) * span + hi)  # one integer per pair
    both = np.unique(np.concatenate(pairs))
    return {(int(v // span) - 1, int(v % span) - 1) for v in both.tolist()}


def circle_fit(uv: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Least-squares circle (algebraic fit) through 2-D points: centre, radius and RMS of the
    points' distances from it (m)."""
    x, y = uv[:, 0] - uv[:, 0].mean(), uv[:, 1] - uv[:, 1].mean()
    A = np.stack([x, y, np.ones_like(x)], axis=1)
    sol, *_ = np.linalg.lstsq(A, x * x + y * y, rcond=None)
    c = sol[:2] / 2
    r = float(np.sqrt(max(sol[2] + c @ c, 0.0)))
    rms = float(np.sqrt(np.mean((np.hypot(x - c[0], y - c[1]) - r) ** 2)))
    return c + uv.mean(axis=0), r, rms


def one_cylinder(uv_a: np.ndarray, uv_b: np.ndarray, *, max_radius: float = 0.15,
                 max_rms: float = 0.004, min_span: float = np.pi) -> bool:
    """Whether two footprints (plane coordinates, m) lie on one circle: one least-squares
    circle of radius at most ``max_radius`` fits their union within ``max_rms``, and
    together they go round at least ``min_span`` (rad) of it (the front of a cup's outer
    wall and the back of its inner wall seen over the rim; two objects side by side lie
    on no one circle)."""
    q = np.concatenate([uv_a[:: max(1, uv_a.shape[0] // 200)],
                        uv_b[:: max(1, uv_b.shape[0] // 200)]])
    if q.shape[0] < 10 or np.ptp(q, axis=0).max() > 2 * max_radius:
        return False
    c, r, rms = circle_fit(q)
    if not (0 < r <= max_radius and rms <= max_rms):
        return False
    ang = np.sort(np.arctan2(q[:, 1] - c[1], q[:, 0] - c[0]))
    gaps = np.diff(np.concatenate([ang, [ang[0] + 2 * np.pi]]))
    return bool(2 * np.pi - gaps.max() >= min_span)
