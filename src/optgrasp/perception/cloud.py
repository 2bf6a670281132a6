"""Point clouds: an organized (H, W, 3) float32 array with NaN for invalid pixels.

Clouds come from a depth image (:func:`from_depth`) or a file (:func:`load_cloud`:
``.pcd``, ``.ply``, ``.npz``). A cloud is expressed in the camera's optical
frame (z forward, x right, y down) or in the robot's base frame (z up); the
``frame`` attribute says which.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from types import MappingProxyType

import numpy as np

from optgrasp.errors import InvalidInput
from optgrasp.poses import check_pose

FRAMES = ("camera", "base")


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of a depth camera, in pixels."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self) -> None:
        for name in ("fx", "fy"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise InvalidInput(f"intrinsics {name} must be a positive number, got {value!r}")
        for name in ("width", "height"):
            value = getattr(self, name)
            if int(value) != value or value <= 0:
                raise InvalidInput(f"intrinsics {name} must be a positive integer, got {value!r}")


#: Kinect (v1) depth camera, 640x480 (the values the thesis' sensor uses).
KINECT = Intrinsics(fx=525.0, fy=525.0, cx=319.5, cy=239.5, width=640, height=480)


@dataclass(frozen=True, eq=False)
class PointCloud:
    """An organized ``(H, W, 3)`` or unorganized ``(N, 3)`` float32 cloud, metres.

    ``colors`` is ``(..., 3)`` uint8 RGB, ``labels`` ``(...)`` integer labels,
    both shaped like the points without the last axis; ``fields`` keeps every
    other per-point field read from a file. Invalid points are NaN in all
    three coordinates. Infinite coordinates are rejected.
    """

    points: np.ndarray
    frame: str = "camera"
    colors: np.ndarray | None = None
    labels: np.ndarray | None = None
    fields: Mapping[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        pts = self.points
        if not isinstance(pts, np.ndarray):
            raise InvalidInput(f"points must be a numpy array, got {type(pts).__name__}")
        if pts.dtype != np.float32:
            if pts.dtype.kind != "f":
                raise InvalidInput(
                    f"points must be floating point (float32), got dtype {pts.dtype}")
            pts = pts.astype(np.float32)
            object.__setattr__(self, "points", pts)
        if pts.ndim not in (2, 3) or pts.shape[-1] != 3:
            raise InvalidInput(f"points must have shape (H, W, 3) or (N, 3), got {pts.shape}")
        if self.frame not in FRAMES:
            raise InvalidInput(f"frame must be one of {FRAMES}, got {self.frame!r}")
        n_inf = int(np.count_nonzero(np.isinf(pts)))
        if n_inf:
            raise InvalidInput(
                f"points contain {n_inf} infinite values (use NaN for invalid pixels)")
        shape = pts.shape[:-1]
        if self.colors is not None:
            colors = np.asarray(self.colors)
            if colors.shape != shape + (3,):
                raise InvalidInput(f"colors must have shape {shape + (3,)}, got {colors.shape}")
            if colors.dtype != np.uint8:
                raise InvalidInput(f"colors must be uint8 RGB, got dtype {colors.dtype}")
            object.__setattr__(self, "colors", colors)
        if self.labels is not None:
            labels = np.asarray(self.labels)
            if labels.shape != shape:
                raise InvalidInput(f"labels must have shape {shape}, got {labels.shape}")
            if labels.dtype.kind not in "iu":
                raise InvalidInput(f"labels must be integers, got dtype {labels.dtype}")
            object.__setattr__(self, "labels", labels)
        if not isinstance(self.fields, Mapping):
            raise InvalidInput(f"fields must be a mapping of name -> array, got "
                               f"{type(self.fields).__name__}")
        for name, values in self.fields.items():
            if np.shape(values)[: len(shape)] != shape:
                raise InvalidInput(f"field {name!r} has shape {np.shape(values)}, expected {shape}")
        object.__setattr__(self, "fields", MappingProxyType(dict(self.fields)))

    @property
    def organized(self) -> bool:
        """True for an ``(H, W, 3)`` grid."""
        return self.points.ndim == 3

    @property
    def shape(self) -> tuple[int, ...]:
        """Grid shape ``(H, W)`` or ``(N,)``."""
        return self.points.shape[:-1]

    @property
    def size(self) -> int:
        """Number of points, valid or not."""
        return int(np.prod(self.shape))

    @property
    def flat(self) -> np.ndarray:
        """``(N, 3)`` view of the points (no copy)."""
        return self.points.reshape(-1, 3)

    @cached_property
    def valid(self) -> np.ndarray:
        """Boolean mask, shaped like the grid, of points with finite coordinates."""
        p = self.points
        # one NaN test of the coordinates' sum (NaN if any is; inf is rejected on creation)
        with np.errstate(over="ignore", invalid="ignore"):
            return ~np.isnan(p[..., 0] + p[..., 1] + p[..., 2])

    @cached_property
    def valid_indices(self) -> np.ndarray:
        """Flat indices of the valid points."""
        return np.flatnonzero(self.valid)

    def transform(self, T: np.ndarray, frame: str = "base") -> PointCloud:
        """Return the cloud expressed in another frame: ``p' = R p + t``.

        ``T`` is the 4x4 pose of the cloud's current frame in the new frame
        (``T_base_camera`` to go from "camera" to "base").
        """
        T = check_pose(T, "T")
        R = T[:3, :3].astype(np.float32)
        t = T[:3, 3].astype(np.float32)
        pts = self.flat @ R.T
        pts += t
        return PointCloud(
            points=pts.reshape(self.points.shape),
            frame=frame,
            colors=self.colors,
            labels=self.labels,
            fields=self.fields,
        )


def from_depth(
    depth: np.ndarray,
    intrinsics: Intrinsics = KINECT,
    T_base_camera: np.ndarray | None = None,
    colors: np.ndarray | None = None,
) -> PointCloud:
    """Back-project a depth image (metres along the optical axis; 0 or NaN = no data).

    Returns an organized cloud in the camera frame, or in the base frame when
    ``T_base_camera`` (4x4 pose of the optical frame in the base frame) is given.
    """
    depth = np.asarray(depth)
    if depth.ndim != 2:
        raise InvalidInput(f"depth must be a 2-D image, got shape {depth.shape}")
    if depth.dtype.kind not in "fiu":
        raise InvalidInput(f"depth must be numeric, got dtype {depth.dtype}")
    if depth.shape != (intrinsics.height, intrinsics.width):
        raise InvalidInput(
            f"depth shape {depth.shape} does not match intrinsics "
            f"{intrinsics.height}x{intrinsics.width}"
        )
    z = depth.astype(np.float32)
    if np.any(np.isinf(z)):
        raise InvalidInput("depth contains infinite values")
    if np.any(z < 0):
        raise InvalidInput(f"depth contains negative values (min {np.nanmin(z)})")
    z = np.where(z > 0, z, np.float32(np.nan))
    u = (np.arange(intrinsics.width, dtype=np.float32) - intrinsics.cx) / intrinsics.fx
    v = (np.arange(intrinsics.height, dtype=np.float32) - intrinsics.cy) / intrinsics.fy
    pts = np.empty(depth.shape + (3,), dtype=np.float32)
    pts[..., 0] = u[None, :] * z
    pts[..., 1] = v[:, None] * z
    pts[..., 2] = z
    cloud = PointCloud(points=pts, frame="camera", colors=colors)
    return cloud if T_base_camera is None else cloud.transform(T_base_camera)


def _unpack_rgb(packed: np.ndarray) -> np.ndarray:
    """PCL's packed ``rgb``/``rgba`` (0xAARRGGBB in a uint32 or float32) -> uint8 RGB."""
    as_u32 = (np.ascontiguousarray(packed).view(np.uint32) if packed.dtype.itemsize == 4
              else packed.astype(np.uint32))
    rgb = np.empty(as_u32.shape + (3,), dtype=np.uint8)
    rgb[..., 0] = (as_u32 >> 16) & 0xFF
    rgb[..., 1] = (as_u32 >> 8) & 0xFF
    rgb[..., 2] = as_u32 & 0xFF
    return rgb


def _labels(values: np.ndarray, path: Path) -> np.ndarray:
    """A label field as int64; a float field only when every value is a whole number."""
    if values.dtype.kind in "iu":
        return values.astype(np.int64)
    if values.dtype.kind != "f":
        raise InvalidInput(f"{path}: the label field has type {values.dtype}, not a number")
    whole = np.isfinite(values) & (values == np.round(values)) & (np.abs(values) < 2.0**53)
    if not whole.all():
        k = int(np.flatnonzero(~whole)[0])
        raise InvalidInput(f"{path}: label of point {k} is {values.reshape(-1)[k]!r}: labels "
                           "must be whole numbers (a float label field is not truncated)")
    return values.astype(np.int64)


def _from_fields(columns: dict[str, np.ndarray], shape: tuple[int, ...], path: Path) -> PointCloud:
    missing = [c for c in ("x", "y", "z") if c not in columns]
    if missing:
        raise InvalidInput(f"{path} has no {'/'.join(missing)} field: not a point cloud")
    pts = np.stack([columns[c].astype(np.float32) for c in ("x", "y", "z")], axis=-1)
    pts[~np.all(np.isfinite(pts), axis=-1)] = np.nan
    colors = None
    if "rgba" in columns or "rgb" in columns:
        colors = _unpack_rgb(columns.get("rgba", columns.get("rgb")))
    elif all(c in columns for c in ("red", "green", "blue")):
        colors = np.stack([columns[c] for c in ("red", "green", "blue")], axis=-1).astype(np.uint8)
    labels = _labels(columns["label"], path) if "label" in columns else None
    extra = {k: v.reshape(shape + v.shape[1:]) for k, v in columns.items()
             if k not in ("x", "y", "z")}
    return PointCloud(
        points=pts.reshape(shape + (3,)),
        frame="camera",
        colors=None if colors is None else colors.reshape(shape + (3,)),
        labels=None if labels is None else labels.reshape(shape),
        fields=extra,
    )


def _read_pcd(path: Path) -> PointCloud:
    from pypcd4 import PointCloud as PcdCloud

    try:
        pcd = PcdCloud.from_path(path)
    except Exception as exc:  # pypcd4 raises assorted errors on malformed headers
        raise InvalidInput(f"{path} is not a readable PCD file: {exc}") from exc
    meta = pcd.metadata
    data = np.atleast_1d(pcd.pc_data)  # one ASCII point comes back as a 0-d record
    n = data.shape[0]
    if meta.width * meta.height != n or meta.points != n:
        raise InvalidInput(
            f"{path}: the header says WIDTH {meta.width} x HEIGHT {meta.height} = "
            f"{meta.width * meta.height} points and POINTS {meta.points}, but the file holds "
            f"{n} points: a truncated or inconsistent PCD")
    columns = {name: data[name] for name in data.dtype.names}
    shape = (meta.height, meta.width) if meta.height > 1 else (n,)
    return _from_fields(columns, shape, path)


def _read_ply(path: Path) -> PointCloud:
    from plyfile import PlyData

    try:
        ply = PlyData.read(str(path))
        vertex = ply["vertex"]
    except Exception as exc:
        raise InvalidInput(f"{path} is not a readable PLY point cloud: {exc}") from exc
    columns = {p.name: np.asarray(vertex[p.name]) for p in vertex.properties}
    return _from_fields(columns, (len(vertex.data),), path)


def _read_npz(path: Path) -> PointCloud:
    try:
        npz = np.load(path, allow_pickle=False)
    except Exception as exc:
        raise InvalidInput(f"{path} is not a readable .npz archive: {exc}") from exc
    with npz:
        if "points" not in npz.files:
            raise InvalidInput(
                f"{path} has no 'points' array (found {npz.files}): not a point cloud")
        arrays = {}
        for k in npz.files:
            try:
                arrays[k] = npz[k]
            except Exception as exc:  # object arrays, corrupt or truncated members
                raise InvalidInput(f"{path}: member {k!r} cannot be read: {exc}") from exc
    frame = str(arrays["frame"]) if "frame" in arrays else "camera"
    extra = {k: v for k, v in arrays.items() if k not in ("points", "colors", "labels", "frame")}
    labels = arrays.get("labels")
    return PointCloud(
        points=arrays["points"],
        frame=frame,
        colors=arrays.get("colors"),
        labels=None if labels is None else _labels(labels, path),
        fields=extra,
    )


def save_npz(path: str | Path, cloud: PointCloud) -> None:
    """Write a cloud (points, frame, colours, labels, fields) to an ``.npz`` archive."""
    arrays: dict[str, np.ndarray] = {"points": cloud.points, "frame": np.array(cloud.frame)}
    if cloud.colors is not None:
        arrays["colors"] = cloud.colors
    if cloud.labels is not None:
        arrays["labels"] = cloud.labels
    arrays.update({k: np.asarray(v) for k, v in cloud.fields.items()})
    np.savez_compressed(path, **arrays)


_READERS = {".pcd": _read_pcd, ".ply": _read_ply, ".npz": _read_npz}


def load_cloud(path: str | Path, T_base_camera: np.ndarray | None = None) -> PointCloud:
    """Read a ``.pcd`` (any encoding), ``.ply`` or ``.npz`` cloud.

    The cloud is in the camera frame as stored; with ``T_base_camera`` (4x4 pose
    of the camera's optical frame in the base frame, e.g. from the head
    kinematics) it is returned in the base frame.
    """
    path = Path(path)
    reader = _READERS.get(path.suffix.lower())
    if reader is None:
        raise InvalidInput(f"unknown point cloud format {path.suffix!r} for {path} "
                           "(use .pcd, .ply or .npz)")
    if not path.is_file():
        raise InvalidInput(f"point cloud file {path} does not exist")
    cloud = reader(path)
    if T_base_camera is not None:
        if cloud.frame != "camera":
            raise InvalidInput(f"{path} is already in the {cloud.frame!r} frame; "
                               "T_base_camera not applicable")
        cloud = cloud.transform(T_base_camera)
    return cloud
