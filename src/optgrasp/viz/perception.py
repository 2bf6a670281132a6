"""Perception results in the viewer: the cloud in its colours, the table patch, the objects.

Every function draws under a meshcat path ``vis`` and takes ``T``, the 4x4
pose of the data's frame (the cloud's or scene's ``frame``) in the viewer's
frame; it returns points (N, 3) in the viewer's frame worth keeping in the
camera's view.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from optgrasp.errors import InvalidInput
from optgrasp.viz import checks, shapes
from optgrasp.viz.colors import OBJECT_PALETTE, TABLE, height_colors

#: Largest number of cloud points drawn by default (about 0.6 MB of HTML).
MAX_POINTS = 40_000
#: Side (m) of the table patch drawn when no cloud tells its extent.
DEFAULT_PATCH = 0.8
PATCH_THICKNESS = 0.004


def _apply(T: NDArray[np.float64], pts: NDArray[Any]) -> NDArray[np.float64]:
    return np.asarray(pts, dtype=float) @ T[:3, :3].T + T[:3, 3]


def _points_array(cloud: Any) -> NDArray[np.float32]:
    pts = getattr(cloud, "points", None)
    if pts is None:
        raise InvalidInput(f"cloud must have .points (a PointCloud), got {type(cloud).__name__}")
    pts = np.asarray(pts)
    if pts.ndim not in (2, 3) or pts.shape[-1] != 3:
        raise InvalidInput(f"cloud points must have shape (H, W, 3) or (N, 3), got {pts.shape}")
    return pts.reshape(-1, 3)


def subsample(n_valid: int, max_points: int) -> NDArray[np.intp]:
    """Evenly spaced picks (indices into the valid points), at most ``max_points``."""
    if n_valid <= max_points:
        return np.arange(n_valid)
    return np.linspace(0, n_valid - 1, max_points).round().astype(np.intp)


def draw_cloud(vis: Any, cloud: Any, T: NDArray[np.float64], max_points: int = MAX_POINTS,
               point_size: float = 0.005) -> tuple[NDArray[np.float64], int]:
    """The cloud's valid points (at most ``max_points``, evenly spread over the grid) in
    their colours, or coloured by height when the cloud has none. Returns the 2nd and
    98th percentile corners of the drawn points and their number."""
    max_points = checks.count(max_points, "max_points")
    point_size = checks.positive(point_size, "point_size")
    flat = _points_array(cloud)
    valid = np.flatnonzero(np.isfinite(flat).all(axis=1))
    picked = valid[subsample(valid.size, max_points)]
    pts = _apply(T, flat[picked]).astype(np.float32)
    colors = getattr(cloud, "colors", None)
    if colors is not None:
        rgb = np.asarray(colors).reshape(-1, 3)[picked].astype(np.uint8)
    else:
        rgb = np.round(255 * height_colors(pts[:, 2])).astype(np.uint8)
    vis.set_object(shapes.points(pts, rgb, point_size))
    if pts.shape[0] == 0:
        return np.zeros((0, 3)), 0
    lo, hi = np.percentile(pts, [2, 98], axis=0)
    return np.array([lo, hi]), int(pts.shape[0])


def plane_frame(normal: NDArray[np.float64], centre: NDArray[np.float64],
                x_dir: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """A 4x4 frame at ``centre`` with z = ``normal`` and x along ``x_dir`` (made orthogonal)."""
    z = normal / np.linalg.norm(normal)
    if x_dir is None or np.linalg.norm(x_dir - (x_dir @ z) * z) < 1e-9:
        x_dir = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = x_dir - (x_dir @ z) * z
    x /= np.linalg.norm(x)
    F = np.eye(4)
    F[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    F[:3, 3] = centre
    return F


def draw_table(vis: Any, plane: Any, T: NDArray[np.float64], cloud: Any = None,
               near: Sequence[NDArray[np.float64]] = (),
               name: str = "scene.plane") -> NDArray[np.float64]:
    """A thin patch on the table plane: the rectangle (aligned with the principal axes)
    around the inliers of ``cloud`` when given, else a square of ``DEFAULT_PATCH`` m
    centred below the ``near`` points (viewer frame) or at the plane's closest point."""
    n = checks.vector(getattr(plane, "normal", None), f"{name}.normal", 3)
    if np.linalg.norm(n) < 1e-9:
        raise InvalidInput(f"{name}.normal is the zero vector")
    offset = checks.vector([getattr(plane, "offset", np.nan)], f"{name}.offset", 1)[0]
    scale = np.linalg.norm(n)
    n_d, offset = n / scale, offset / scale
    n_v = T[:3, :3] @ n_d
    p_v = _apply(T, -offset * n_d)
    inliers = getattr(plane, "inliers", None)
    if cloud is not None and inliers is not None:
        flat = _points_array(cloud)
        mask = np.asarray(inliers, dtype=bool).reshape(-1)
        if mask.size != flat.shape[0]:
            raise InvalidInput(f"{name}.inliers has {mask.size} entries but the cloud has "
                               f"{flat.shape[0]} points")
        pts = _apply(T, flat[mask & np.isfinite(flat).all(axis=1)])
    else:
        pts = np.zeros((0, 3))
    if pts.shape[0] >= 3:
        centre0 = pts.mean(axis=0)
        F = plane_frame(n_v, centre0 - ((centre0 - p_v) @ n_v) * n_v)
        local = (pts - F[:3, 3]) @ F[:3, :3]
        cov = np.cov(local[:, :2].T)
        _, vecs = np.linalg.eigh(cov)
        major = F[:3, :3] @ np.array([vecs[0, 1], vecs[1, 1], 0.0])
        F = plane_frame(n_v, F[:3, 3], major)
        local = (pts - F[:3, 3]) @ F[:3, :3]
        lo, hi = local[:, :2].min(axis=0), local[:, :2].max(axis=0)
        F[:3, 3] += F[:3, :2] @ ((lo + hi) / 2)
        size = np.maximum(hi - lo, 0.01)
    else:
        near_pts = np.array([np.asarray(p, dtype=float) for p in near]).reshape(-1, 3)
        c = near_pts.mean(axis=0) if near_pts.size else p_v
        F = plane_frame(n_v, c - ((c - p_v) @ n_v) * n_v)
        size = np.array([DEFAULT_PATCH, DEFAULT_PATCH])
    # the patch's top face lies on the plane
    F_box = F.copy()
    F_box[:3, 3] -= n_v * PATCH_THICKNESS / 2
    vis.set_object(shapes.box([size[0], size[1], PATCH_THICKNESS], TABLE, opacity=0.85))
    vis.set_transform(F_box)
    corners = np.array([[sx, sy, 0.0, 1.0] for sx in (-0.5, 0.5) for sy in (-0.5, 0.5)])
    corners[:, :2] *= size
    return (F @ corners.T).T[:, :3]


def draw_object(vis: Any, obj: Any, T: NDArray[np.float64], index: int,
                name: str | None = None, with_points: bool = False) -> NDArray[np.float64]:
    """Object ``index``: its box (or cylinder) see-through in a palette colour, its frame's
    axes, and (``with_points``) its own points."""
    name = name or f"scene.objects[{index}]"
    F = T @ checks.pose(getattr(obj, "frame", None), f"{name}.frame")
    ext = checks.vector(getattr(obj, "extents", None), f"{name}.extents", 3)
    if np.any(ext < 0):
        raise InvalidInput(f"{name}.extents must be non-negative lengths, got {ext.tolist()}")
    ext = np.maximum(ext, 1e-3)
    rgb = OBJECT_PALETTE[index % len(OBJECT_PALETTE)]
    radius = float(getattr(obj, "radius", 0.0) or 0.0)
    if getattr(obj, "shape", "box") == "cylinder" and np.isfinite(radius) and radius > 0:
        mesh, fix = shapes.cylinder(radius, ext[2], rgb, opacity=0.45)
        vis["shape"].set_object(mesh)
        vis["shape"].set_transform(F @ fix)
    else:
        vis["shape"].set_object(shapes.box(ext, rgb, opacity=0.45))
        vis["shape"].set_transform(F)
    vis["frame"].set_object(shapes.triad(max(0.05, 0.6 * float(ext.max()))))
    vis["frame"].set_transform(F)
    if with_points and getattr(obj, "points", None) is not None:
        pts = np.asarray(obj.points, dtype=float).reshape(-1, 3)
        pts = pts[np.isfinite(pts).all(axis=1)]
        pts = _apply(T, pts[subsample(pts.shape[0], 5_000)]).astype(np.float32)
        rgb8 = np.tile(np.round(255 * np.asarray(rgb)).astype(np.uint8), (pts.shape[0], 1))
        vis["points"].set_object(shapes.points(pts, rgb8, 0.005))
    half = (-0.5, 0.5)
    corners = np.array([[sx, sy, sz, 1.0] for sx in half for sy in half for sz in half])
    corners[:, :3] *= ext
    return (F @ corners.T).T[:, :3]
