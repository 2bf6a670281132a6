"""Synthetic table scenes: ray-cast boxes and cylinders into an organized Kinect-like cloud.

Ground truth comes with every scene: per-pixel labels (0 invalid, 1 table,
10 background, 20 + 10 k for object k, so that ``label // 10 - 2`` is the
object's index, as in the mOSD data), object poses and dimensions.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from optgrasp.errors import InvalidInput
from optgrasp.perception.cloud import KINECT, Intrinsics, PointCloud, check_pose
from optgrasp.robot import load_robot

LABEL_INVALID = 0
LABEL_TABLE = 1
LABEL_BACKGROUND = 10


def object_label(k: int) -> int:
    """Label of the k-th object (0-based) of a scene."""
    return 20 + 10 * k


def _rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _tf(xyz: tuple[float, float, float], R: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = xyz
    return T


def head_camera_pose(pan: float = 0.0, tilt: float = 0.85) -> np.ndarray:
    """4x4 pose of Justina's Kinect optical frame in the base frame for the head angles
    (rad; positive tilt looks down), from the robot model's head kinematics."""
    return _justina().camera_pose(pan, tilt)


@functools.lru_cache(maxsize=1)
def _justina():

    return load_robot()


@dataclass(frozen=True)
class ObjectModel:
    """A catalogue object: ``size`` = (length x, width y, height z) metres; a cylinder has
    length = width = diameter."""

    name: str
    shape: str
    size: tuple[float, float, float]


#: The thesis' seven test objects. Dimensions are ASSUMED (the thesis gives only
#: estimated heights); shapes are the primitive each is approximated by. Every
#: narrow side is under the assumed 0.10 m opening of the gripper, because the
#: thesis' robot grasped each object with it (7-8 times in 10 with orientation
#: information): the controller's 75 mm is its grip between the handles, the
#: book is a narrow one and the bag's is its folded top.
CATALOGUE: dict[str, ObjectModel] = {
    m.name: m
    for m in (
        ObjectModel("cereal box", "box", (0.19, 0.07, 0.24)),
        ObjectModel("juice box", "box", (0.095, 0.06, 0.135)),
        ObjectModel("milk drink", "cylinder", (0.065, 0.065, 0.09)),
        ObjectModel("game controller", "box", (0.15, 0.075, 0.045)),
        ObjectModel("chocolate bar", "box", (0.16, 0.06, 0.021)),
        ObjectModel("book", "box", (0.20, 0.075, 0.03)),
        ObjectModel("paper bag", "box", (0.18, 0.075, 0.22)),
    )
}


#: wall and bottom thickness (m) of a "cup" scene object (an open upright cylinder: a cup, a
#: bowl, a pot)
CUP_WALL = 0.004
CUP_BOTTOM = 0.008


@dataclass(frozen=True)
class SceneObject:
    """A box, an upright cylinder or a cup (a cylinder open at the top, walls
    :data:`CUP_WALL` thick) standing at (x, y) with yaw (rad) about z, base frame.

    ``z`` is the height of its bottom face; None puts it on the table top.
    """

    name: str
    shape: str
    size: tuple[float, float, float]
    x: float
    y: float
    yaw: float = 0.0
    z: float | None = None

    def __post_init__(self) -> None:
        if self.shape not in ("box", "cylinder", "cup"):
            raise InvalidInput(
                f"object shape must be 'box', 'cylinder' or 'cup', got {self.shape!r}")
        size = tuple(float(v) for v in self.size)
        if len(size) != 3 or not all(np.isfinite(v) and v > 0 for v in size):
            raise InvalidInput(f"object size must be three positive lengths, got {self.size!r}")
        if self.shape != "box" and abs(size[0] - size[1]) > 1e-9:
            raise InvalidInput(f"a {self.shape} needs length == width (diameter), got {size!r}")
        if self.shape == "cup" and (size[0] <= 2 * CUP_WALL or size[2] <= CUP_BOTTOM):
            raise InvalidInput(f"a cup needs a diameter over {2 * CUP_WALL} m and a height over "
                               f"{CUP_BOTTOM} m (its walls and bottom), got {size!r}")
        object.__setattr__(self, "size", size)

    def pose(self, table_height: float) -> np.ndarray:
        """4x4 pose of the object's centre (z up, x along its length) in the base frame."""
        bottom = table_height if self.z is None else self.z
        return _tf((self.x, self.y, bottom + self.size[2] / 2), _rot_z(self.yaw))


def place(name: str, x: float, y: float, yaw: float = 0.0) -> SceneObject:
    """A catalogue object standing on the table at (x, y) with yaw (rad)."""
    if name not in CATALOGUE:
        raise InvalidInput(f"unknown catalogue object {name!r} (known: {sorted(CATALOGUE)})")
    m = CATALOGUE[name]
    return SceneObject(m.name, m.shape, m.size, x, y, yaw)


@dataclass(frozen=True)
class Table:
    """A rectangular table top at ``height`` (m) spanning x_range, y_range in the base frame."""

    height: float = 0.75
    x_range: tuple[float, float] = (0.25, 1.15)
    y_range: tuple[float, float] = (-0.6, 0.6)


@dataclass(frozen=True)
class DepthNoise:
    """Kinect-like depth noise: sigma_z = a + b (z - 0.4)^2 metres, disparity quantisation,
    edge dropout."""

    a: float = 0.0012
    b: float = 0.0019
    quantise: bool = True
    baseline: float = 0.075
    subpixel: float = 1.0 / 8.0
    edge_jump: float = 0.02
    dropout: float = 0.0


@dataclass(frozen=True, eq=False)
class SyntheticScene:
    """A rendered scene and its ground truth (poses in the base frame)."""

    cloud: PointCloud
    labels: np.ndarray
    objects: tuple[SceneObject, ...]
    poses: tuple[np.ndarray, ...]
    table: Table
    camera_pose: np.ndarray
    intrinsics: Intrinsics
    noise: DepthNoise | None = field(default=None)


def _hit_box(o: np.ndarray, D: np.ndarray, pose: np.ndarray, size: np.ndarray) -> np.ndarray:
    R, c = pose[:3, :3], pose[:3, 3]
    ol = R.T @ (o - c)
    Dl = D @ R
    Dl = np.where(np.abs(Dl) < 1e-12, 1e-12, Dl)
    half = size / 2
    t1 = (-half - ol) / Dl
    t2 = (half - ol) / Dl
    tmin = np.minimum(t1, t2).max(axis=1)
    tmax = np.maximum(t1, t2).min(axis=1)
    return np.where((tmax >= tmin) & (tmin > 0), tmin, np.inf)


def _hit_cylinder(o: np.ndarray, D: np.ndarray, pose: np.ndarray, size: np.ndarray) -> np.ndarray:
    R, c = pose[:3, :3], pose[:3, 3]
    ol = R.T @ (o - c)
    Dl = D @ R
    r, hz = size[0] / 2, size[2] / 2
    a = Dl[:, 0] ** 2 + Dl[:, 1] ** 2
    b = 2 * (ol[0] * Dl[:, 0] + ol[1] * Dl[:, 1])
    cc = ol[0] ** 2 + ol[1] ** 2 - r * r
    disc = b * b - 4 * a * cc
    with np.errstate(invalid="ignore", divide="ignore"):
        t_side = (-b - np.sqrt(disc)) / (2 * a)
    zs = ol[2] + t_side * Dl[:, 2]
    t = np.where((disc >= 0) & (t_side > 0) & (np.abs(zs) <= hz), t_side, np.inf)
    dz = np.where(np.abs(Dl[:, 2]) < 1e-12, 1e-12, Dl[:, 2])
    for zc in (hz, -hz):
        tc = (zc - ol[2]) / dz
        xy2 = (ol[0] + tc * Dl[:, 0]) ** 2 + (ol[1] + tc * Dl[:, 1]) ** 2
        t = np.where((tc > 0) & (xy2 <= r * r) & (tc < t), tc, t)
    return t


def _cylinder_roots(ol: np.ndarray, Dl: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
    """Ray parameters where the rays ``ol + t Dl`` (object frame) cross the infinite upright
    cylinder of radius ``r`` (near, far; NaN where they miss it)."""
    a = Dl[:, 0] ** 2 + Dl[:, 1] ** 2
    b = 2 * (ol[0] * Dl[:, 0] + ol[1] * Dl[:, 1])
    cc = ol[0] ** 2 + ol[1] ** 2 - r * r
    with np.errstate(invalid="ignore", divide="ignore"):
        root = np.sqrt(b * b - 4 * a * cc)
        return (-b - root) / (2 * a), (-b + root) / (2 * a)


def _hit_cup(o: np.ndarray, D: np.ndarray, pose: np.ndarray, size: np.ndarray) -> np.ndarray:
    """Nearest hit of each ray on an open cup: outer wall, rim, inner wall seen from inside,
    inner floor."""
    R, c = pose[:3, :3], pose[:3, 3]
    ol = R.T @ (o - c)
    Dl = D @ R
    ro, hz = size[0] / 2, size[2] / 2
    ri, floor = ro - CUP_WALL, -hz + CUP_BOTTOM
    dz = np.where(np.abs(Dl[:, 2]) < 1e-12, 1e-12, Dl[:, 2])
    t = np.full(D.shape[0], np.inf)

    def take(tc: np.ndarray, ok: np.ndarray) -> None:
        np.copyto(t, tc, where=ok & (tc > 0) & (tc < t))

    with np.errstate(invalid="ignore"):
        near, _ = _cylinder_roots(ol, Dl, ro)
        take(near, np.abs(ol[2] + near * Dl[:, 2]) <= hz)  # outer wall
        _, far = _cylinder_roots(ol, Dl, ri)
        zf = ol[2] + far * Dl[:, 2]
        take(far, (zf >= floor) & (zf <= hz))  # inner wall, from inside
        for zc, lo, hi in ((hz, ri, ro), (floor, 0.0, ri)):  # rim, inner floor
            tc = (zc - ol[2]) / dz
            rr = np.hypot(ol[0] + tc * Dl[:, 0], ol[1] + tc * Dl[:, 1])
            take(tc, (rr >= lo) & (rr <= hi))
    return t


def _hit_horizontal(o: np.ndarray, D: np.ndarray, z: float, xr=None, yr=None) -> np.ndarray:
    dz = np.where(np.abs(D[:, 2]) < 1e-12, 1e-12, D[:, 2])
    t = (z - o[2]) / dz
    ok = t > 0
    if xr is not None:
        px = o[0] + t * D[:, 0]
        py = o[1] + t * D[:, 1]
        ok &= (px >= xr[0]) & (px <= xr[1]) & (py >= yr[0]) & (py <= yr[1])
    return np.where(ok, t, np.inf)


def apply_noise(z: np.ndarray, noise: DepthNoise, fx: float,
                rng: np.random.Generator) -> np.ndarray:
    """The Kinect noise model on an ``(H, W)`` depth image ``z`` (m, NaN = no return):
    distance-dependent Gaussian depth noise, disparity quantisation, and pixels lost at
    depth edges (and at random, ``noise.dropout``) set to inf; ``fx`` (px) is the focal
    length. Returns a new image."""
    finite = np.isfinite(z)
    zn = z.copy()
    zf = z[finite]
    zf = zf + (noise.a + noise.b * (zf - 0.4) ** 2) * rng.standard_normal(zf.shape)
    if noise.quantise:
        disparity = fx * noise.baseline / zf
        disparity = np.round(disparity / noise.subpixel) * noise.subpixel
        with np.errstate(divide="ignore"):  # a disparity rounded to 0 is out of range: inf
            zf = fx * noise.baseline / disparity
    zn[finite] = zf
    # the sensor loses pixels at depth discontinuities (shadow and mixed pixels)
    jump = np.zeros(z.shape, dtype=bool)
    zz = np.where(finite, z, 0.0)
    for axis in (0, 1):
        diff = np.abs(np.diff(zz, axis=axis)) > noise.edge_jump * np.maximum(1.0, np.minimum(
            np.take(zz, range(zz.shape[axis] - 1), axis=axis),
            np.take(zz, range(1, zz.shape[axis]), axis=axis)))
        if axis == 0:
            jump[1:] |= diff
            jump[:-1] |= diff
        else:
            jump[:, 1:] |= diff
            jump[:, :-1] |= diff
    drop = jump & finite
    if noise.dropout > 0:
        drop |= rng.random(z.shape) < noise.dropout
    zn[drop] = np.inf
    return zn


def make_scene(
    objects: list[SceneObject] | tuple[SceneObject, ...] = (),
    table: Table = Table(),
    camera_pose: np.ndarray | None = None,
    intrinsics: Intrinsics = KINECT,
    noise: DepthNoise | None = DepthNoise(),
    rng: np.random.Generator | int | None = 0,
    frame: str = "base",
    floor: bool = True,
    wall_x: float | None = None,
) -> SyntheticScene:
    """Render an organized cloud of ``objects`` on ``table`` seen from ``camera_pose``.

    ``camera_pose`` is the 4x4 pose of the optical frame in the base frame
    (default: Justina's head, pan 0, tilt 0.85 rad). ``noise=None`` renders
    exact depths. ``floor`` adds the floor at z = 0 and ``wall_x`` a wall
    x = wall_x (both labelled background). The cloud is in ``frame``.
    """
    T = head_camera_pose() if camera_pose is None else check_pose(camera_pose, "camera_pose")
    if frame not in ("base", "camera"):
        raise InvalidInput(f"frame must be 'base' or 'camera', got {frame!r}")
    objects = tuple(objects)
    for obj in objects:
        if not isinstance(obj, SceneObject):
            raise InvalidInput(f"objects must be SceneObject instances, got {type(obj).__name__}")
    rng = np.random.default_rng(rng)
    H, W = intrinsics.height, intrinsics.width
    u = (np.arange(W) - intrinsics.cx) / intrinsics.fx
    v = (np.arange(H) - intrinsics.cy) / intrinsics.fy
    rays = np.stack(np.broadcast_arrays(u[None, :], v[:, None], np.ones((H, W))),
                    axis=-1).reshape(-1, 3)
    o = T[:3, 3]
    D = rays @ T[:3, :3].T
    t = np.full(H * W, np.inf)
    labels = np.zeros(H * W, dtype=np.int32)

    def merge(tt: np.ndarray, label: int) -> None:
        closer = tt < t
        t[closer] = tt[closer]
        labels[closer] = label

    if floor:
        merge(_hit_horizontal(o, D, 0.0), LABEL_BACKGROUND)
    if wall_x is not None:
        dx = np.where(np.abs(D[:, 0]) < 1e-12, 1e-12, D[:, 0])
        tw = (wall_x - o[0]) / dx
        merge(np.where(tw > 0, tw, np.inf), LABEL_BACKGROUND)
    merge(_hit_horizontal(o, D, table.height, table.x_range, table.y_range), LABEL_TABLE)
    poses = tuple(obj.pose(table.height) for obj in objects)
    for k, (obj, pose) in enumerate(zip(objects, poses, strict=True)):
        hit = {"box": _hit_box, "cylinder": _hit_cylinder, "cup": _hit_cup}[obj.shape]
        merge(hit(o, D, pose, np.asarray(obj.size)), object_label(k))
    z = t.reshape(H, W)
    if noise is not None:
        z = apply_noise(z, noise, intrinsics.fx, rng)
    z = np.where(np.isfinite(z), z, np.nan)
    labels = labels.reshape(H, W)
    labels[np.isnan(z)] = LABEL_INVALID
    pts = (rays.reshape(H, W, 3) * z[..., None]).astype(np.float32)
    cloud = PointCloud(points=pts, frame="camera", labels=labels)
    if frame == "base":
        cloud = cloud.transform(T)
    return SyntheticScene(cloud, labels, objects, poses, table, T, intrinsics, noise)

