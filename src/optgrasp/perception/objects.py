"""Objects on the table: points above the plane, inside the table's extent, split into objects.

Candidates are the points between ``margin`` and ``max_height`` above the
plane; an object is kept when most of its points project inside the convex
hull of the table inliers (a polygonal prism). They are clustered on an occupancy grid of the
table plane (Euclidean clustering at the grid's resolution); a cluster whose footprint
has a narrow neck (two objects touching at a corner or an edge) is split
where an erosion of the footprint separates it into substantial parts. On an
organized cloud the clusters are cut further into the image grid's surfaces and
the surfaces of one object joined again (containers, nested pieces, cups); an
object standing on another gives it the points at or below its support's top.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import QhullError

from optgrasp.errors import InvalidInput
from optgrasp.perception.cloud import PointCloud
from optgrasp.perception.columns import col_min, col_ptp, in_box, take_rows
from optgrasp.perception.containers import container_roots, image_neighbours, one_cylinder
from optgrasp.perception.fragments import merge_fragments
from optgrasp.perception.grid import work_segments
from optgrasp.perception.hull import convex_hull
from optgrasp.perception.orientation import Features, describe, plane_basis, top_height
from optgrasp.perception.plane import Plane, dot3, main_regions
from optgrasp.perception.support import Layout, nested_pieces, percentiles, supports

#: the smallest step (m) between neighbouring tops on the footprint grid that separates them,
#: about three times the Kinect's depth noise at 1 m (with the median-filtered height map)
HEIGHT_FLOOR = 0.006
#: the narrowest footprint (m) that is an object
MIN_WIDTH = 0.015
#: the least share of an object's image pixels that are inside it (all four neighbours in it):
#: a streak of mixed pixels along an occluding edge, one or two pixels wide, has none
MIN_INTERIOR = 0.2
#: how far apart (m) the tops of two surfaces of one container may be (its rim)
RIM_TOL = 0.02


@dataclass(frozen=True, eq=False)
class DetectedObject(Features):
    """One object on the table, in the cloud's frame (metres): its :class:`Features`
    and where its points are.

    ``indices`` are flat indices of its points in the cloud (``points`` is a
    copy of them); ``frame`` is the 4x4 object frame (z = table normal, x =
    the footprint's long side, origin at the box centre); ``extents`` =
    (length, width, height) of that box; ``height`` is the box's own (top minus ``bottom``);
    ``centroid`` the mean of the points (biased toward the visible side);
    ``axes`` the thesis' PCA axes (rows, scaled by the standard deviation);
    ``shape`` a hint, "box" or "cylinder" (then ``radius`` > 0);
    ``footprint`` the box's four bottom corners (4, 3); ``bottom`` the
    height of the box's bottom above the table (0 on the table, the top of
    the object below for one standing on another) and ``supported_by`` the
    index of that object in the same detection list (None on the table).
    """

    indices: np.ndarray
    points: np.ndarray
    bottom: float = 0.0
    supported_by: int | None = None

    @property
    def size(self) -> int:
        """Number of points."""
        return int(self.indices.size)

    @property
    def yaw(self) -> float:
        """Angle (rad) of the object's x axis about the table normal, from the frame's x axis
        projected on the table."""
        n = self.frame[:3, 2]
        e1, e2 = plane_basis(n)
        x = self.frame[:3, 0]
        return float(np.arctan2(x @ e2, x @ e1))

    def mask(self, shape: tuple[int, ...]) -> np.ndarray:
        """Boolean mask of the object's points on a cloud grid of ``shape``."""
        m = np.zeros(int(np.prod(shape)), dtype=bool)
        m[self.indices] = True
        return m.reshape(shape)


def make_object(cloud: PointCloud, indices: np.ndarray, plane: Plane, *, bottom: float = 0.0,
                supported_by: int | None = None) -> DetectedObject:
    """Measure the object made of the cloud points at flat ``indices`` (its box from ``bottom``, m
    above the table, up)."""
    pts = take_rows(cloud.flat, indices)
    f: Features = describe(pts, plane.normal, plane.offset, bottom=bottom)
    return DetectedObject(**{k.name: getattr(f, k.name) for k in fields(Features)},
                          indices=indices, points=pts, bottom=bottom, supported_by=supported_by)


def stacking(cloud: PointCloud, plane: Plane, groups: list[np.ndarray],
             signed: np.ndarray | None = None) -> list[tuple[float, int | None]]:
    """For each group, (bottom height above the table, index of the group it stands on or None)."""
    if len(groups) < 2:
        return [(0.0, None)] * len(groups)
    e1, e2 = plane_basis(plane.normal)
    uv, hs = [], []
    for g in groups:
        q = g[:: max(1, g.size // 3000)]
        p = take_rows(cloud.flat, q)
        uv.append(np.stack([dot3(p, e1), dot3(p, e2)], axis=1).astype(float))
        hs.append(plane.signed_distance(p) if signed is None else signed[q])
    layout = Layout(uv, hs)
    out: list[tuple[float, int | None]] = []
    for b in supports(layout):
        out.append((0.0, None) if b is None else (float(top_height(hs[b])), int(b)))
    return out


def _table_hull(flat: np.ndarray, plane: Plane, e1: np.ndarray, e2: np.ndarray,
                max_points: int) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Vertices (V, 2, counter-clockwise) and bounding box of the convex hull of the projected
    inliers, or None.

    On an organized cloud only the table's main regions in the image count
    (:func:`optgrasp.perception.plane.main_regions`), so that a strip of a
    wall or of furniture at the table's height does not stretch the table.
    """
    support = plane.support if plane.support is not None else main_regions(
        plane.inliers.reshape(-1), plane.inliers.shape)
    idx = np.flatnonzero(support.reshape(-1))
    if idx.size < 3:
        return None
    if idx.size > max_points:
        idx = idx[:: idx.size // max_points + 1]
    pts = take_rows(flat, idx)
    uv = np.stack([dot3(pts, e1), dot3(pts, e2)], axis=1).astype(float)
    try:
        corners = convex_hull(uv).vertices
    except QhullError:
        return None
    return corners, corners.min(axis=0), corners.max(axis=0)


def segment_objects(
    cloud: PointCloud,
    plane: Plane,
    signed: np.ndarray | None = None,
    *,
    margin: float = 0.015,
    max_height: float = 0.5,
    min_points: int = 150,
    min_cells: int = 8,
    cell: float = 0.005,
    neck_cells: int = 2,
    min_part_cells: int = 40,
    hull_points: int = 6000,
    hull_margin: float = 0.01,
    hull_reach: float = 0.15,
    min_inside: float = 0.5,
    max_length: float = 0.8,
    height_step: float = 0.02,
    merge_occluded: bool = True,
    min_piece: int = 20,
    segmentation: str = "grid",
    stride: int = 2,
    grid_options: dict | None = None,
) -> list[np.ndarray]:
    """Flat point indices of each object on the table, largest first.

    ``signed`` may pass the signed distances the plane fit already computed.
    Clusters are connected components of an occupancy grid of ``cell``-sized
    squares on the plane (closed by one cell, so gaps up to about two cells
    are bridged) in which neighbouring cells are joined only if their top
    heights differ by less than ``height_step`` (so that a box standing on
    another is a separate object); a component is split when eroding it by ``neck_cells``
    cells leaves two or more parts of ``min_part_cells`` cells each.
    Groups of fewer than ``min_points`` points or ``min_cells`` cells, or
    longer than ``max_length`` (a wall, a shelf), are dropped, and so are
    groups with less than ``min_inside`` of their points over the table
    (inside its hull, ``hull_margin`` tolerance) unless their lowest points
    touch the table (an object at the edge of the visible table stays whole);
    only candidates within ``hull_reach`` of the hull's bounding box are
    clustered at all; with ``merge_occluded`` the pieces of an object cut in two by a
    nearer one are re-joined (:mod:`optgrasp.perception.fragments`).

    With ``segmentation="grid"`` (organized clouds) the footprint clusters are
    intersected with the image-grid surfaces of :mod:`optgrasp.perception.grid`
    (depth jumps, concave creases, colour edges; ``grid_options`` go to
    :func:`~optgrasp.perception.grid.work_segments`), computed on every
    ``stride``-th pixel; pieces of fewer than ``min_piece`` points are dropped
    and the pieces of one object joined (:func:`_join_pieces`). ``"footprint"``
    keeps the footprint clusters alone.
    """
    _check_segmentation(cloud, plane, margin, max_height, cell, segmentation, stride)
    flat = cloud.flat
    s = plane.signed_distance(flat) if signed is None else signed
    above = (s > margin) & (s < max_height)
    above_idx = np.flatnonzero(above)
    grid = segmentation == "grid" and cloud.organized
    k = int(stride) if grid else 1
    scale = k * k  # full-resolution points per work pixel
    cand = _work_pixels(above, cloud.shape, k)
    if cand.size * scale < min_points:
        return []
    e1, e2 = plane_basis(plane.normal)
    pts = take_rows(flat, cand)
    uv = np.stack([dot3(pts, e1), dot3(pts, e2)], axis=1).astype(float)
    cand, uv, inside, box = _near_table(_table_hull(flat, plane, e1, e2, hull_points), cand, uv,
                                        hull_reach, hull_margin)
    if cand.size * scale < min_points:
        return []
    point_label, cells = _label_candidates(cloud, cand, uv, s, above_idx, k, grid, box, (e1, e2),
                                           (cell, height_step, neck_cells, min_part_cells),
                                           grid_options or {})
    pieces = _pieces(cand, uv, point_label, inside, scale, min_piece)
    if cells is None and len(pieces) > 1:
        pieces = _join_pieces(pieces, cloud, s, margin, k)
    interior = _image_interior(cloud, cand, point_label, k)
    keep = [(g, u) for g, u, lab, ins in pieces
            if _is_object(g, u, lab, ins, s, cells, scale, min_points, min_cells, max_length,
                          min_inside, margin)
            and (interior is None or interior[g].mean() >= MIN_INTERIOR)]
    return _final_groups(keep, s, (above, above_idx), cloud, plane, k, merge_occluded)


def _join_pieces(pieces, cloud: PointCloud, s, margin: float, k: int):
    """The image-grid pieces of one object joined: those round a container's seen inside
    (:func:`~optgrasp.perception.containers.container_roots`), a piece lying over a larger
    one and reaching below its top but not wholly below it
    (:func:`~optgrasp.perception.support.nested_pieces`), and image neighbours with one top
    on one circle, the outside and inside of a cup
    (:func:`~optgrasp.perception.containers.one_cylinder`)."""
    n = len(pieces)
    labels = _piece_labels(pieces, cloud.shape, k)
    pieces = _join_containers(pieces, labels, cloud, s, margin, k)
    pieces, tops = _join_nested(pieces, s)
    # a join leaves fewer pieces; the work-grid labels of unchanged pieces serve again
    return _join_cylinders(pieces, cloud, k, labels if len(pieces) == n else None, tops)


def _final_groups(keep, s, above, cloud: PointCloud, plane: Plane, k: int,
                  merge_occluded: bool) -> list[np.ndarray]:
    """The kept pieces' flat indices at full resolution, the pieces of an object cut in two
    by a nearer one re-joined (``merge_occluded``), largest first; ``above`` = (mask, flat
    indices) of the candidates."""
    above, above_idx = above
    groups = [g for g, _ in keep]
    if merge_occluded and cloud.organized and len(groups) > 1:
        thin = [s[g[:: max(1, g.size // 2000)]] for g in groups]
        heights, lows, middles = percentiles(thin, (98.0, 2.0, 50.0))
        groups = merge_fragments(groups, cloud.shape, heights, [u for _, u in keep], above,
                                 plane.inliers.reshape(-1), lows=lows, middles=middles)
    if k > 1:
        groups = _full_resolution(groups, above_idx, cloud.points, k)
    groups.sort(key=lambda g: -g.size)
    return groups


def _pieces(cand, uv, point_label, inside, scale: int, min_piece: int) -> list:
    """(indices, plane coordinates, label, over-the-table flags) of each label's candidates,
    those of at least ``min_piece`` full-resolution points (``scale`` per work pixel)."""
    order = np.argsort(point_label, kind="stable")
    bounds = np.flatnonzero(np.diff(point_label[order])) + 1
    share_inside = (np.ones(cand.size) if inside is None else inside.astype(float))[order]
    return [(g, u, lab, ins) for g, u, lab, ins in zip(
        np.split(cand[order], bounds), np.split(take_rows(uv, order), bounds),
        point_label[order][np.concatenate([[0], bounds])], np.split(share_inside, bounds),
        strict=True)
        if g.size * scale >= min_piece]


def _check_segmentation(cloud, plane, margin, max_height, cell, segmentation, stride) -> None:
    if not isinstance(cloud, PointCloud) or not isinstance(plane, Plane):
        raise InvalidInput("segment_objects needs a PointCloud and its Plane")
    if plane.inliers.shape != cloud.shape:
        raise InvalidInput(
            f"plane inlier mask {plane.inliers.shape} does not match cloud {cloud.shape}")
    if not (0 <= margin < max_height):
        raise InvalidInput(
            f"need 0 <= margin < max_height, got margin={margin}, max_height={max_height}")
    if cell <= 0:
        raise InvalidInput(f"cell must be a positive size in metres, got {cell!r}")
    if segmentation not in ("grid", "footprint"):
        raise InvalidInput(f"segmentation must be 'grid' or 'footprint', got {segmentation!r}")
    if int(stride) < 1:
        raise InvalidInput(f"stride must be a positive integer, got {stride!r}")


def _near_table(hull, cand, uv, hull_reach: float, hull_margin: float):
    """The candidates within ``hull_reach`` (m) of the table hull's bounding box, whether each
    is over the table (None without a hull) and that box, in plane coordinates."""
    if hull is None:
        return cand, uv, None, None
    corners, lo_box, hi_box = hull
    near = in_box(uv, lo_box - hull_reach, hi_box + hull_reach)
    near = np.flatnonzero(near)
    cand, uv = cand[near], take_rows(uv, near)
    inside = inside_convex(uv, corners, hull_margin)
    return cand, uv, inside, (lo_box - hull_reach, hi_box + hull_reach)


def inside_convex(uv: np.ndarray, corners: np.ndarray, margin: float) -> np.ndarray:
    """Whether each point ``uv`` (N, 2) lies inside the convex polygon ``corners`` (V, 2,
    counter-clockwise) grown by ``margin`` (m): each point is tested against the one edge
    facing it from the polygon's centre."""
    c = corners.mean(axis=0)
    ang = np.arctan2(corners[:, 1] - c[1], corners[:, 0] - c[0])
    start = int(np.argmin(ang))
    corners, ang = np.roll(corners, -start, axis=0), np.roll(ang, -start)
    a = np.arctan2(uv[:, 1] - c[1], uv[:, 0] - c[0])
    k = (np.searchsorted(ang, a, side="right") - 1) % len(corners)  # sector: edge k -> k + 1
    p0, p1 = corners[k], corners[(k + 1) % len(corners)]
    e = p1 - p0
    # outward distance from the edge's line (the polygon lies to the left of each edge)
    cross = e[:, 0] * (uv[:, 1] - p0[:, 1]) - e[:, 1] * (uv[:, 0] - p0[:, 0])
    return -cross / np.maximum(np.hypot(e[:, 0], e[:, 1]), 1e-12) <= margin


def _is_object(g, u, lab, ins, s, cells, scale, min_points, min_cells, max_length, min_inside,
               margin, min_width: float = MIN_WIDTH) -> bool:
    """Whether a piece is large enough, not longer than ``max_length`` nor narrower than
    ``min_width`` (a strip of mixed pixels along an edge) and over the visible table, or
    standing on it just beyond the visible part."""
    if g.size * scale < min_points or (cells is not None and cells[lab] < min_cells) \
            or col_ptp(u).max() > max_length or _width(u) < min_width:
        return False
    return bool(ins.mean() >= min_inside or np.percentile(s[g], 2) < margin + 0.02)


def _image_interior(cloud: PointCloud, cand: np.ndarray, label: np.ndarray,
                    k: int) -> np.ndarray | None:
    """Flat mask (cloud size) of the candidates whose four neighbours on the work grid (every
    ``k``-th pixel) are candidates with the same label; None for an unorganized cloud."""
    if not cloud.organized:
        return None
    H, W = cloud.shape
    img = np.zeros((H // k + 3, W // k + 3), dtype=np.int64)
    r, c = cand // W // k + 1, cand % W // k + 1
    img[r, c] = label + 1
    mine = img[r, c]
    same = ((img[r - 1, c] == mine) & (img[r + 1, c] == mine)
            & (img[r, c - 1] == mine) & (img[r, c + 1] == mine))
    out = np.zeros(cloud.size, dtype=bool)
    out[cand] = same
    return out


def _width(uv: np.ndarray) -> float:
    """Width (m) of a footprint: the spread of its points across their main axis, as the
    width of a uniformly filled strip (sqrt(12) standard deviations)."""
    q = uv[:: max(1, uv.shape[0] // 2000)]
    if q.shape[0] < 3:
        return 0.0
    return float(np.sqrt(12.0 * max(np.linalg.eigvalsh(np.cov(q.T))[0], 0.0)))


def _label_candidates(cloud: PointCloud, cand: np.ndarray, uv: np.ndarray, s: np.ndarray,
                      above_idx: np.ndarray, k: int, grid: bool, box: tuple | None, basis: tuple,
                      footprint: tuple, grid_options: dict) -> tuple[np.ndarray, np.ndarray | None]:
    """Labels of the candidates: footprint clusters (filled from every candidate within ``box`` on
    the plane), intersected with the image-grid surfaces when ``grid``; cells per footprint
    label (None with the grid)."""
    cell, height_step, neck_cells, min_part_cells = footprint
    if k > 1:  # the footprint grid is filled from every candidate, as dense as the cloud
        full = above_idx
        pf = take_rows(cloud.flat, full)
        uv_full = np.stack([dot3(pf, basis[0]), dot3(pf, basis[1])], axis=1).astype(float)
        if box is not None:
            near = in_box(uv_full, box[0], box[1])
            near = np.flatnonzero(near)
            full, uv_full = full[near], take_rows(uv_full, near)
        point_label, cells = _footprint_labels(uv_full, s[full], cell, height_step, neck_cells,
                                               min_part_cells, query=uv)
    else:
        point_label, cells = _footprint_labels(uv, s[cand], cell, height_step, neck_cells,
                                               min_part_cells)
    if grid:
        # surfaces of the image grid, split further where the footprint says two objects
        grid_label = _grid_labels(cloud, cand, k, grid_options)
        return grid_label * np.int64(point_label.max() + 1) + point_label, None
    return point_label, cells


def _work_pixels(above: np.ndarray, shape: tuple[int, ...], k: int) -> np.ndarray:
    """Flat indices of the candidates on every ``k``-th row and column (all of them for k = 1)."""
    if k == 1:
        return np.flatnonzero(above)
    H, W = shape
    a = above.reshape(H, W)
    rows, cols = np.nonzero(a[::k, ::k])
    return (rows * k) * W + cols * k


def _full_resolution(groups: list[np.ndarray], above: np.ndarray, points: np.ndarray,
                     k: int, max_gap: float = 0.03) -> list[np.ndarray]:
    """Each group's full-resolution candidates (``above``: the flat indices of all of them,
    increasing; the groups' own are on every ``k``-th row and column).

    A pixel whose 3 x 3 work cells around its own hold one group joins it;
    where they hold several, it joins the group of the nearest (in 3-D)
    labelled work pixel among them, if nearer than ``max_gap`` (m): at a
    boundary between two objects each pixel goes to its own surface.
    """
    H, W = points.shape[:2]
    work = np.zeros((-(-H // k), -(-W // k)), dtype=np.int32)
    for j, g in enumerate(groups):  # the groups are on the work grid
        work[g // W // k, g % W // k] = j + 1
    rows, cols = np.flatnonzero(work.any(axis=1)), np.flatnonzero(work.any(axis=0))
    idx = above
    if rows.size == 0:
        return []
    # the work is confined to the groups' bounding box on the work grid, one cell around
    r0, c0 = max(rows[0] - 1, 0), max(cols[0] - 1, 0)
    r1, c1 = min(rows[-1] + 2, work.shape[0]), min(cols[-1] + 2, work.shape[1])
    lab = np.pad(work[r0:r1, c0:c1], 1)
    hi = ndimage.maximum_filter(lab, size=3)
    lo = ndimage.minimum_filter(np.where(lab > 0, lab, np.iinfo(np.int32).max), size=3)
    ri, ci = (idx // W) // k - r0 + 1, (idx % W) // k - c0 + 1
    near = (ri >= 0) & (ri < lab.shape[0]) & (ci >= 0) & (ci < lab.shape[1])
    near = np.flatnonzero(near)
    idx, ri, ci = idx[near], ri[near], ci[near]
    top = hi[ri, ci]
    owner = np.where(top == lo[ri, ci], top, 0)  # one object around: no choice
    mixed = np.flatnonzero((top > 0) & (owner == 0))
    if mixed.size:
        p = points.reshape(-1, 3)[idx[mixed]]
        rm, cm = ri[mixed], ci[mixed]
        best = np.full(mixed.size, max_gap**2, dtype=np.float32)
        pick = np.zeros(mixed.size, dtype=np.int32)
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                lj = lab[rm + di, cm + dj]
                rep = points[np.clip((rm + di - 1 + r0) * k, 0, H - 1),
                             np.clip((cm + dj - 1 + c0) * k, 0, W - 1)]
                d = p - rep
                d2 = np.einsum("ij,ij->i", d, d)
                better = (lj > 0) & (d2 < best)
                best[better], pick[better] = d2[better], lj[better]
        owner[mixed] = pick
    out = [idx[owner == j] for j in range(1, len(groups) + 1)]
    return [g for g in out if g.size]


def _piece_labels(pieces: list[tuple], shape: tuple[int, int], k: int) -> np.ndarray:
    """Piece index + 1 of each pixel of the work grid (every ``k``-th pixel; 0 for none)."""
    H, W = shape
    labels = np.zeros((-(-H // k), -(-W // k)), dtype=np.int64)
    flat = np.concatenate([g for g, _, _, _ in pieces])
    sizes = np.array([g.size for g, _, _, _ in pieces])
    labels[flat // W // k, flat % W // k] = np.repeat(np.arange(1, len(pieces) + 1), sizes)
    return labels


def _thin_heights(pieces: list[tuple], s: np.ndarray) -> list[np.ndarray]:
    """The heights of at most about 2000 evenly spread points of each piece (percentiles need
    no more)."""
    return [s[g[:: max(1, g.size // 2000)]] for g, _, _, _ in pieces]


def _join_containers(pieces: list[tuple], labels: np.ndarray, cloud: PointCloud, s: np.ndarray,
                     margin: float, k: int) -> list[tuple]:
    """Join the surfaces round the open inside of a container (:func:`container_roots`), on
    the work grid (every ``k``-th pixel; ``labels`` from :func:`_piece_labels`)."""
    sw = s.reshape(cloud.shape)[::k, ::k]
    with np.errstate(invalid="ignore"):
        low = np.abs(sw) <= margin
    root = container_roots(labels, low, percentiles(_thin_heights(pieces, s), 98.0))
    return _merge_roots(pieces, root)


def _join_cylinders(pieces: list[tuple], cloud: PointCloud, k: int, labels: np.ndarray | None,
                    tops: np.ndarray, min_points_piece: int = 40) -> list[tuple]:
    """Join the neighbours in the image (work grid, every ``k``-th pixel; ``labels`` from
    :func:`_piece_labels`, or None to make them) whose ``tops`` (m) are within
    :data:`RIM_TOL` and whose footprints lie on one circle (:func:`one_cylinder`), both of at
    least ``min_points_piece`` full-resolution points: the outside and the inside of a cup."""
    if labels is None:
        labels = _piece_labels(pieces, cloud.shape, k)
    sizes = np.array([g.size for g, _, _, _ in pieces]) * k * k
    root = list(range(len(pieces)))
    for a, b in sorted(image_neighbours(labels)):
        if root[a] != root[b] and min(sizes[a], sizes[b]) >= min_points_piece \
                and abs(tops[a] - tops[b]) <= RIM_TOL \
                and one_cylinder(pieces[a][1], pieces[b][1]):
            ra, rb = root[a], root[b]
            root = [ra if r == rb else r for r in root]
    return _merge_roots(pieces, root)


def _join_nested(pieces: list[tuple], s: np.ndarray) -> tuple[list[tuple], np.ndarray]:
    """Join the surfaces of one object that the image grid separated (:func:`nested_pieces`);
    the pieces and their tops (98th percentile heights, m)."""
    layout = Layout([u for _, u, _, _ in pieces], _thin_heights(pieces, s))
    joined = _merge_roots(pieces, nested_pieces(layout))
    if len(joined) == len(pieces):
        return joined, layout.top
    return joined, percentiles(_thin_heights(joined, s), 98.0)


def _merge_roots(pieces: list[tuple], root: list[int]) -> list[tuple]:
    """One piece per root: the pieces with that root concatenated (label of the first)."""
    by_root: dict[int, list[int]] = {}
    for k, r in enumerate(root):
        by_root.setdefault(r, []).append(k)
    out = []
    for r in sorted(by_root):
        members = [pieces[k] for k in by_root[r]]
        if len(members) == 1:
            out.append(members[0])
            continue
        out.append((np.concatenate([m[0] for m in members]),
                    np.concatenate([m[1] for m in members]),
                    members[0][2], np.concatenate([m[3] for m in members])))
    return out


def _footprint_labels(uv: np.ndarray, h: np.ndarray, cell: float, height_step: float,
                      neck_cells: int, min_part_cells: int,
                      query: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Labels of the points ``query`` (default ``uv``) from the occupancy grid of the table plane
    filled with the points ``uv`` at heights ``h``, and cells per label."""
    lo = col_min(uv) - 2 * cell
    ii, jj = _cells(uv, lo, cell)
    shape = (int(ii.max()) + 3, int(jj.max()) + 3)
    hmap = np.full(shape[0] * shape[1], -np.inf)
    np.maximum.at(hmap, ii * shape[1] + jj, np.asarray(h, dtype=float))  # one dtype: fast path
    hmap = hmap.reshape(shape)
    seen = np.isfinite(hmap)
    occ = ndimage.binary_closing(seen, structure=np.ones((3, 3), bool)) | seen
    hmap = np.where(seen, hmap, ndimage.maximum_filter(hmap, size=3))
    labels, n_comp = _height_components(occ, hmap, height_step, HEIGHT_FLOOR)
    if neck_cells > 0 and n_comp > 0:
        labels = _split_necks(seen, labels, n_comp, neck_cells, min_part_cells)
    if query is not None:
        ii, jj = _cells(query, lo, cell)
        ii, jj = np.clip(ii, 0, shape[0] - 1), np.clip(jj, 0, shape[1] - 1)
    return labels[ii, jj], np.bincount(labels.ravel())


def _cells(uv: np.ndarray, lo: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of the ``cell``-sized square holding each point ``uv`` (N, 2), the grid
    starting at ``lo``."""
    return (((uv[:, 0] - lo[0]) / cell).astype(np.int64),
            ((uv[:, 1] - lo[1]) / cell).astype(np.int64))


def _grid_labels(cloud: PointCloud, cand: np.ndarray, k: int, options: dict) -> np.ndarray:
    """Labels of the candidates from the image-grid segmentation (:mod:`optgrasp.perception.grid`)
    on every ``k``-th pixel."""
    H, W = cloud.shape
    r, c = cand // W // k, cand % W // k
    mask = np.zeros((-(-H // k), -(-W // k)), dtype=bool)
    mask[r, c] = True
    labels, _ = work_segments(cloud.points, mask, cloud.colors, step=k, **options)
    return labels[r, c].astype(np.int64)


_OFFSETS = ((0, 1), (1, 0), (1, 1), (1, -1))



def _height_components(occ: np.ndarray, hmap: np.ndarray, step: float,
                       floor: float = np.inf, factor: float = 3.0) -> tuple[np.ndarray, int]:
    """Label occupied cells, 8-connected unless their top heights differ by ``step`` or more,
    or by ``floor`` or more and ``factor`` times the steps just before and after them in the
    same direction (a step between two flat tops, not a slope)."""
    rows, cols = occ.shape
    # the step test runs on the median-filtered map, and needs the step in the raw map too (the
    # filter moves a tall object's edge cells to the lower neighbour's height)
    stepped = np.isfinite(floor)
    if stepped:
        hp = np.pad(np.where(occ, _median_heights(occ, hmap), np.nan), 3, constant_values=np.nan)
        hr = np.pad(np.where(occ, hmap, np.nan), 3, constant_values=np.nan)
    links = []
    # 4-connected when steps are tested (a diagonal link would cross a one-cell cut line)
    for di, dj in _OFFSETS[:2] if stepped else _OFFSETS:
        a = (slice(0, rows - di), slice(max(0, -dj), cols - max(0, dj)))
        b = (slice(di, rows), slice(max(0, -dj) + dj, cols - max(0, dj) + dj))
        with np.errstate(invalid="ignore"):
            cut = np.abs(hmap[a] - hmap[b]) >= step
            if stepped:  # (di, dj) is (0, 1) or (1, 0): a starts at the corner
                shape = (rows - di, cols - dj)
                cut |= (_height_step(hp, shape, di, dj, floor, factor)
                        & _height_step(hr, shape, di, dj, floor / 2, 0.0))
        links.append((a, b, occ[a] & occ[b] & ~cut))
    if stepped:
        return _label_links(occ, links[0][2], links[1][2])
    node = np.full(occ.shape, -1, dtype=np.int64)
    n_nodes = int(np.count_nonzero(occ))
    node[occ] = np.arange(n_nodes)
    src = np.concatenate([node[a][ok] for a, _, ok in links])
    dst = np.concatenate([node[b][ok] for _, b, ok in links])
    graph = coo_matrix((np.ones(src.size, dtype=np.int8), (src, dst)), shape=(n_nodes, n_nodes))
    n_comp, comp = connected_components(graph, directed=False)
    labels = np.zeros(occ.shape, dtype=np.int64)
    labels[occ] = comp + 1
    return labels, int(n_comp)


def _label_links(occ: np.ndarray, across: np.ndarray, down: np.ndarray) -> tuple[np.ndarray, int]:
    """Components (labels from 1 in raster order of their first cell, and their count) of the
    cells ``occ`` (R, C) joined by the links to the next cell in the row (``across``, (R, C-1))
    and in the column (``down``, (R-1, C)): one 4-connected labelling of the grid with a pixel
    between every two cells, set where they are linked."""
    rows, cols = occ.shape
    big = np.zeros((2 * rows - 1, 2 * cols - 1), dtype=bool)
    big[::2, ::2] = occ
    big[::2, 1::2] = across
    big[1::2, ::2] = down
    lab, n = ndimage.label(big)
    return lab[::2, ::2].astype(np.int64), int(n)


def _height_step(hp: np.ndarray, shape: tuple[int, int], di: int, dj: int,
                 floor: float, factor: float) -> np.ndarray:
    """Whether the links from the cells of the top-left ``shape`` block to the next ones along
    (di, dj) on the height map ``hp`` (padded by 3 NaN cells) cross a step: over the link, or
    over it and one cell either side (a cell holding both tops), the height changes by
    ``floor`` or more and by ``factor`` times the change over the next cell out on either side
    (the slope there; NaN counts as flat). The cell beside a sharp step is so cut from both
    sides: it may hold the edge of either top, and the image grid decides its pixels."""
    def h(k: int) -> np.ndarray:
        r, c = 3 + k * di, 3 + k * dj
        return hp[r:r + shape[0], c:c + shape[1]]

    def slope(x: np.ndarray) -> np.ndarray:  # |x| with NaN as 0 and inf as the largest float
        a = np.abs(x)
        a[np.isnan(a)] = 0.0
        return np.minimum(a, np.finfo(a.dtype).max, out=a)

    near = np.fmax(slope(h(0) - h(-1)), slope(h(2) - h(1)))
    d1 = np.abs(h(1) - h(0))
    far = np.fmax(slope(h(-1) - h(-2)), slope(h(3) - h(2)))
    d3 = np.abs(h(2) - h(-1))
    return ((d1 >= floor) & (d1 > factor * near)) | ((d3 >= floor) & (d3 > (factor + 1) * far))


def _median_heights(occ: np.ndarray, hmap: np.ndarray) -> np.ndarray:
    """The height map median-filtered over 3 x 3 cells (steps kept, the noise of the per-cell
    maximum reduced); cells outside ``occ`` take their nearest occupied cell's value first."""
    if not occ.any():
        return hmap
    ii, jj = ndimage.distance_transform_edt(~occ, return_distances=False, return_indices=True)
    return _median3(hmap[ii, jj])


def _median3(a: np.ndarray) -> np.ndarray:
    """The 3 x 3 median filter of ``a`` (edges repeated, as ``ndimage.median_filter(a, 3,
    mode="nearest")``): the fifth of the nine shifted copies, by one partition."""
    p = np.pad(a, 1, mode="edge")
    h, w = a.shape
    shifted = np.stack([p[i:i + h, j:j + w] for i in range(3) for j in range(3)])
    return np.partition(shifted, 4, axis=0)[4]


def _solidity(mask: np.ndarray) -> float:
    """Cells of a blob over the area of its convex hull (1 for a filled convex shape)."""
    rc = np.argwhere(mask).astype(float)
    try:
        hull = convex_hull(rc)
    except QhullError:
        return 0.0
    return rc.shape[0] / (hull.area + hull.perimeter / 2 + 1.0)


def _split_necks(occ: np.ndarray, labels: np.ndarray, n_comp: int, neck: int, min_cells: int,
                 min_solidity: float = 0.8) -> np.ndarray:
    """Relabel components whose eroded footprint falls apart into several compact, substantial
    parts.

    Parts must be nearly convex (``min_solidity``), so a ring (a bowl's rim) is
    not cut into crescents.
    """
    inner = occ & (ndimage.maximum_filter(labels, size=3) == ndimage.minimum_filter(
        np.where(occ, labels, labels.max() + 1), size=3))
    eroded = ndimage.binary_erosion(inner, structure=np.ones((3, 3), bool), iterations=neck)
    parts, n_parts = ndimage.label(eroded, structure=np.ones((3, 3), int))
    if n_parts < 2:
        return labels
    sizes = np.bincount(parts.ravel(), minlength=n_parts + 1)
    big = sizes >= min_cells
    big[0] = False
    parent = np.zeros(n_parts + 1, dtype=np.int64)
    parent[parts.ravel()] = labels.ravel()
    for k in np.flatnonzero(big):
        big[k] = _solidity(parts == k) >= min_solidity
    per_comp = np.bincount(parent[big], minlength=n_comp + 1)
    split = np.flatnonzero(per_comp >= 2)
    if split.size == 0:
        return labels
    keep = np.where(big[parts], parts, 0)
    ni, nj = ndimage.distance_transform_edt(keep == 0, return_distances=False,
                                            return_indices=True)
    nearest = keep[ni, nj] + n_comp  # new labels after the existing ones
    out = labels.copy()
    in_split = np.isin(labels, split)
    out[in_split] = nearest[in_split]
    return out


def thesis_object(cloud: PointCloud, plane: Plane, signed: np.ndarray | None = None, *,
                  reach: float = 0.5) -> np.ndarray:
    """The thesis' Algorithm 2: one object, flat indices of its points.

    All valid points minus the plane inliers minus the points below the plane
    minus those farther than ``reach`` along the forward axis (base x; camera
    z) from the nearest remaining point.
    """
    flat = cloud.flat
    s = plane.signed_distance(flat) if signed is None else signed
    rest = np.flatnonzero((s > 0) & ~plane.inliers.reshape(-1))
    if rest.size == 0:
        return rest
    fwd = flat[rest, 0 if cloud.frame == "base" else 2]
    return rest[fwd <= fwd.min() + reach]


def detect_objects(cloud: PointCloud, plane: Plane, signed: np.ndarray | None = None, *,
                   method: str = "clusters", **kwargs) -> list[DetectedObject]:
    """All objects on the table (``method="clusters"``) or the thesis' single object
    (``"thesis"``)."""
    if method == "clusters":
        groups = segment_objects(cloud, plane, signed, **kwargs)
    elif method == "thesis":
        idx = thesis_object(cloud, plane, signed, **kwargs)
        groups = [idx] if idx.size >= 3 else []
    else:
        raise InvalidInput(f"unknown object method {method!r} (use 'clusters' or 'thesis')")
    if method == "thesis":
        return [make_object(cloud, g, plane) for g in groups]
    relations = stacking(cloud, plane, groups, signed)
    if any(k is not None for _, k in relations):
        groups = _below_support(cloud, plane, groups, signed, relations)
        relations = stacking(cloud, plane, groups, signed)
    return [make_object(cloud, g, plane, bottom=b, supported_by=k)
            for g, (b, k) in zip(groups, relations, strict=True)]


def _below_support(cloud: PointCloud, plane: Plane, groups: list[np.ndarray],
                   signed: np.ndarray | None, relations: list[tuple[float, int | None]],
                   ) -> list[np.ndarray]:
    """The groups with the points of an object standing on another that lie no higher than
    its bottom (the top of the one below) plus :data:`HEIGHT_FLOOR` (the depth noise of a
    top) given to the one below, largest first.

    Where the faces of a stack are flush, or the top of the lower object shows round the
    upper one, the footprint grid cannot tell the lower object's points from the upper
    one's; but nothing of an object is below its support, and what is at the support's
    height is the support's top face (the upper object's faces only touch it).
    """
    groups = list(groups)
    for a in sorted(range(len(groups)), key=lambda i: -relations[i][0]):
        bottom, b = relations[a]
        if b is None:
            continue
        g = groups[a]
        h = plane.signed_distance(cloud.flat[g]) if signed is None else signed[g]
        low = h < bottom + HEIGHT_FLOOR
        if low.any() and np.count_nonzero(~low) >= 3:
            groups[b] = np.sort(np.concatenate([groups[b], g[low]]))
            groups[a] = g[~low]
    groups.sort(key=lambda g: -g.size)
    return groups
