"""Objects on the table: points above the plane, inside the table's extent, split into objects.

Candidates are the points between ``margin`` and ``max_height`` above the
plane whose projection falls inside the convex hull of the table inliers (a
polygonal prism). They are clustered on an occupancy grid of the table plane
(Euclidean clustering at the grid's resolution); a cluster whose footprint
has a narrow neck (two objects touching at a corner or an edge) is split
where an erosion of the footprint separates it into substantial parts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial import ConvexHull, QhullError

from optgrasp.errors import InvalidInput
from optgrasp.perception.cloud import PointCloud
from optgrasp.perception.orientation import Features, describe, plane_basis
from optgrasp.perception.plane import Plane


@dataclass(frozen=True, eq=False)
class DetectedObject:
    """One object on the table, in the cloud's frame (metres).

    ``indices`` are flat indices of its points in the cloud (``points`` is a
    copy of them); ``frame`` is the 4x4 object frame (z = table normal, x =
    the footprint's long side, origin at the box centre); ``extents`` =
    (length, width, height) of that box; ``height`` is above the table;
    ``centroid`` the mean of the points (biased toward the visible side);
    ``axes`` the thesis' PCA axes (rows, scaled by the standard deviation);
    ``shape`` a hint, "box" or "cylinder" (then ``radius`` > 0);
    ``footprint`` the box's four bottom corners (4, 3).
    """

    indices: np.ndarray
    points: np.ndarray
    centroid: np.ndarray
    box_centre: np.ndarray
    height: float
    extents: np.ndarray
    frame: np.ndarray
    axes: np.ndarray
    eigenvalues: np.ndarray
    shape: str
    radius: float
    footprint: np.ndarray

    @property
    def size(self) -> int:
        """Number of points."""
        return int(self.indices.size)

    @property
    def yaw(self) -> float:
        """Angle (rad) of the object's x axis about the table normal, from the frame's x axis projected on the table."""
        n = self.frame[:3, 2]
        e1, e2 = plane_basis(n)
        x = self.frame[:3, 0]
        return float(np.arctan2(x @ e2, x @ e1))

    def mask(self, shape: tuple[int, ...]) -> np.ndarray:
        """Boolean mask of the object's points on a cloud grid of ``shape``."""
        m = np.zeros(int(np.prod(shape)), dtype=bool)
        m[self.indices] = True
        return m.reshape(shape)


def make_object(cloud: PointCloud, indices: np.ndarray, plane: Plane) -> DetectedObject:
    """Measure the object made of the cloud points at flat ``indices``."""
    pts = cloud.flat[indices]
    f: Features = describe(pts, plane.normal, plane.offset)
    return DetectedObject(
        indices=indices, points=pts, centroid=f.centroid, box_centre=f.box_centre,
        height=f.height, extents=f.extents, frame=f.frame, axes=f.axes,
        eigenvalues=f.eigenvalues, shape=f.shape, radius=f.radius, footprint=f.footprint,
    )


def _table_hull(flat: np.ndarray, plane: Plane, e1: np.ndarray, e2: np.ndarray,
                max_points: int) -> np.ndarray | None:
    """Half-plane equations (F, 3) of the convex hull of the projected inliers, or None."""
    idx = np.flatnonzero(plane.inliers.reshape(-1))
    if idx.size < 3:
        return None
    if idx.size > max_points:
        idx = idx[:: idx.size // max_points + 1]
    pts = flat[idx]
    uv = np.stack([pts @ e1.astype(np.float32), pts @ e2.astype(np.float32)], axis=1).astype(float)
    try:
        return ConvexHull(uv).equations
    except QhullError:
        return None


def segment_objects(
    cloud: PointCloud,
    plane: Plane,
    signed: np.ndarray | None = None,
    *,
    margin: float = 0.015,
    max_height: float = 0.5,
    min_points: int = 80,
    cell: float = 0.005,
    neck_cells: int = 2,
    min_part_cells: int = 40,
    hull_points: int = 6000,
    hull_margin: float = 0.01,
) -> list[np.ndarray]:
    """Flat point indices of each object on the table, largest first.

    ``signed`` may pass the signed distances the plane fit already computed.
    Clusters are connected components of an occupancy grid of ``cell``-sized
    squares on the plane (closed by one cell, so gaps up to about two cells
    are bridged); a component is split when eroding it by ``neck_cells``
    cells leaves two or more parts of ``min_part_cells`` cells each.
    """
    if not isinstance(cloud, PointCloud) or not isinstance(plane, Plane):
        raise InvalidInput("segment_objects needs a PointCloud and its Plane")
    if plane.inliers.shape != cloud.shape:
        raise InvalidInput(f"plane inlier mask {plane.inliers.shape} does not match cloud {cloud.shape}")
    if not (0 <= margin < max_height):
        raise InvalidInput(f"need 0 <= margin < max_height, got margin={margin}, max_height={max_height}")
    if cell <= 0:
        raise InvalidInput(f"cell must be a positive size in metres, got {cell!r}")
    flat = cloud.flat
    s = plane.signed_distance(flat) if signed is None else signed
    cand = np.flatnonzero((s > margin) & (s < max_height))
    if cand.size < min_points:
        return []
    e1, e2 = plane_basis(plane.normal)
    pts = flat[cand]
    uv = np.stack([pts @ e1.astype(np.float32), pts @ e2.astype(np.float32)], axis=1).astype(float)
    eq = _table_hull(flat, plane, e1, e2, hull_points)
    if eq is not None:
        inside = np.all(uv @ eq[:, :2].T + eq[:, 2] <= hull_margin, axis=1)
        cand, uv = cand[inside], uv[inside]
    if cand.size < min_points:
        return []
    lo = uv.min(axis=0) - 2 * cell
    ij = ((uv - lo) / cell).astype(np.int64)
    shape = tuple(ij.max(axis=0) + 3)
    occ = np.zeros(shape, dtype=bool)
    occ[ij[:, 0], ij[:, 1]] = True
    occ = ndimage.binary_closing(occ, structure=np.ones((3, 3), bool))
    labels, n_comp = ndimage.label(occ, structure=np.ones((3, 3), int))
    if neck_cells > 0 and n_comp > 0:
        labels = _split_necks(occ, labels, n_comp, neck_cells, min_part_cells)
    point_label = labels[ij[:, 0], ij[:, 1]]
    order = np.argsort(point_label, kind="stable")
    sorted_labels = point_label[order]
    bounds = np.flatnonzero(np.diff(sorted_labels)) + 1
    groups = [g for g in np.split(cand[order], bounds) if g.size >= min_points]
    groups.sort(key=lambda g: -g.size)
    return groups


def _split_necks(occ: np.ndarray, labels: np.ndarray, n_comp: int, neck: int, min_cells: int) -> np.ndarray:
    """Relabel components whose eroded footprint falls apart into several substantial parts."""
    eroded = ndimage.binary_erosion(occ, structure=np.ones((3, 3), bool), iterations=neck)
    parts, n_parts = ndimage.label(eroded, structure=np.ones((3, 3), int))
    if n_parts < 2:
        return labels
    sizes = np.bincount(parts.ravel(), minlength=n_parts + 1)
    big = sizes >= min_cells
    big[0] = False
    parent = np.zeros(n_parts + 1, dtype=np.int64)
    parent[parts.ravel()] = labels.ravel()
    per_comp = np.bincount(parent[big], minlength=n_comp + 1)
    split = np.flatnonzero(per_comp >= 2)
    if split.size == 0:
        return labels
    keep = np.where(big[parts], parts, 0)
    _, (ni, nj) = ndimage.distance_transform_edt(keep == 0, return_indices=True)
    nearest = keep[ni, nj] + n_comp  # new labels after the existing ones
    out = labels.copy()
    in_split = np.isin(labels, split)
    out[in_split] = nearest[in_split]
    return out


def thesis_object(cloud: PointCloud, plane: Plane, signed: np.ndarray | None = None,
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
    """All objects on the table (``method="clusters"``) or the thesis' single object (``"thesis"``)."""
    if method == "clusters":
        groups = segment_objects(cloud, plane, signed, **kwargs)
    elif method == "thesis":
        idx = thesis_object(cloud, plane, signed, **kwargs)
        groups = [idx] if idx.size >= 3 else []
    else:
        raise InvalidInput(f"unknown object method {method!r} (use 'clusters' or 'thesis')")
    return [make_object(cloud, g, plane) for g in groups]
