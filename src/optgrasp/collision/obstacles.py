"""Every other thing on the table as an obstacle: the other objects and the unexplained points.

A :class:`PointObstacle` covers a point set with one ball per occupied voxel
(``voxel`` m, about 1 cm), centred at the mean of the voxel's points or at the
centre of their bounding box, whichever gives the smaller ball, with the
radius of the farthest point (at most sqrt(3)/2 ``voxel``). Every point lies in
a ball, so the clearance of a shape to the balls (its signed distance to a
ball's centre minus the radius) is never larger than its clearance to the
points: the queries are conservative. They are too pessimistic by at most
``error_bound`` = twice the largest radius (<= sqrt(3) ``voxel``, 17 mm at
1 cm): every ball holds a point within its radius of the centre, and a signed
distance changes by at most the distance moved (it is 1-Lipschitz).

Signed distances of points to the arm's boxes, cylinders, capsules and
spheres, and to any oriented box (fingers, palm, a carried object), are
analytic and vectorised over all (pose, shape) pairs; an obstacle's bounding
box first discards the pairs farther than ``horizon`` (their value is then
that lower bound, above ``horizon``); the balls are grouped in blocks of
:data:`BLOCK` voxels, and only the blocks within ``horizon`` of a shape (by its
signed distance to the block's centre) are refined ball by ball.

Faster than a coal ``OcTree`` of the same points and resolution
(``benchmarks/obstacles.py``, a perceived three-object scene, 15 arm shapes,
the 2-core development machine under load, medians of two runs): 0.06-0.15 ms
per configuration for clearances to the balls exact up to 0.10 m and 0.01 ms
when only the 10 mm margin is asked (``horizon`` = margin), against 2.3-4.1 ms
for coal's shape-to-octree distance (one call per shape and obstacle), which
moreover gives no penetration depth (0 for any overlap). Measured against
coal's distances to the points themselves, the balls' clearance came out 4 mm
below the truth (median; p95 6 mm, never above it).

Obstacles are in the robot's base frame (metres); :func:`scene_obstacles`
takes a perception ``Scene`` (in the cloud's frame) and the camera's pose when
that frame is the camera's. A negative clearance is a penetration depth.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgrasp.collision.geometry import BoxObstacle, Shape, as_box, box_point_distance
from optgrasp.errors import InvalidInput
from optgrasp.perception.table import over_table
from optgrasp.poses import check_pose

#: voxel size (m) of an obstacle's balls
VOXEL = 0.01
#: smallest clearance (m) the checks keep to another object or to unexplained points by
#: default. Measured to the balls, which already lie up to sqrt(3) * VOXEL outside the points
#: (4 mm at the median on the obstacle benchmark), so the clearance to the points is larger;
#: 10 mm here left touching pairs of objects with no grasp at all
OBSTACLE_MARGIN = 0.005
#: pairs farther than this (m) from an obstacle's bounding box are not evaluated exactly
HORIZON = 0.10
#: unexplained points: heights (m) above the table plane that count
MIN_HEIGHT, MAX_HEIGHT = 0.01, 0.50
#: unexplained points within this distance (m) of the target's box belong to the target
TARGET_PAD = 0.02
#: blocks of balls are this many voxels a side
BLOCK = 3
#: most (pair, ball) distances evaluated in one numpy call
_CHUNK = 200_000
_KINDS = ("box", "cylinder", "capsule", "sphere")


@dataclass(frozen=True, eq=False)
class PointObstacle:
    """A point set covered by balls (base frame, m): ``centres`` (M, 3), ``radii`` (M,);
    ``name`` for reports, ``voxel`` the voxel size, ``count`` the number of points,
    ``lower``/``upper`` the corners of the balls' bounding box; the balls grouped in blocks
    of :data:`BLOCK` voxels a side, each with a ball around its balls (``block_centres``
    (B, 3), ``block_radii`` (B,)) and the indices of its balls (``block_balls`` (B, K),
    padded by repeating one)."""

    name: str
    centres: NDArray[np.float64]
    radii: NDArray[np.float64]
    voxel: float
    count: int
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    block_centres: NDArray[np.float64]
    block_radii: NDArray[np.float64]
    block_balls: NDArray[np.int64]

    @property
    def error_bound(self) -> float:
        """How much smaller (m) a clearance to the balls can be than to the points."""
        return 2.0 * float(self.radii.max())


def _check_points(points: ArrayLike, name: str) -> NDArray[np.float64]:
    try:
        p = np.asarray(points, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"{name} must be an (N, 3) array of points (m), got "
                           f"{type(points).__name__}") from exc
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] == 0:
        raise InvalidInput(f"{name} must be an (N, 3) array of points with N >= 1, got shape "
                           f"{p.shape}")
    bad = ~np.all(np.isfinite(p), axis=1)
    if bad.any():
        raise InvalidInput(f"{name} has {int(bad.sum())} non-finite points (NaN or inf), e.g. "
                           f"{p[bad][0].tolist()}")
    return p


def voxelise(points: ArrayLike, voxel: float = VOXEL, name: str = "points") -> PointObstacle:
    """``points`` (N, 3), base frame, m, as a :class:`PointObstacle` of one ball per occupied
    ``voxel`` (m, > 0)."""
    if isinstance(voxel, bool) or not isinstance(voxel, (int, float)) or not (
            math.isfinite(voxel) and voxel > 0):
        raise InvalidInput(f"voxel must be a finite size > 0 (m), got {voxel!r}")
    p = _check_points(points, name)
    inv = _cells(p, voxel)
    m = int(inv.max()) + 1
    counts = np.bincount(inv, minlength=m).astype(float)
    mean = np.stack([np.bincount(inv, p[:, k], m) for k in range(3)], axis=1) / counts[:, None]
    lo, hi = np.full((m, 3), np.inf), np.full((m, 3), -np.inf)
    np.minimum.at(lo, inv, p)
    np.maximum.at(hi, inv, p)
    # two centres, each voxel keeps the one with the smaller ball: the mean of its points
    # (small for a patch of surface), the centre of their bounding box (radius at most half
    # its diagonal, so at most sqrt(3)/2 voxel)
    centres, radii = mean, _radii(p, inv, mean, m)
    mid = 0.5 * (lo + hi)
    r_mid = _radii(p, inv, mid, m)
    use = r_mid < radii
    centres[use], radii[use] = mid[use], r_mid[use]
    radii += 1e-9 * (1.0 + np.abs(centres).max())  # rounding
    return PointObstacle(name, centres, radii, float(voxel), int(p.shape[0]),
                         (centres - radii[:, None]).min(axis=0),
                         (centres + radii[:, None]).max(axis=0),
                         *_blocks(centres, radii, BLOCK * voxel))


def _blocks(centres: NDArray[np.float64], radii: NDArray[np.float64], size: float
            ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """The balls grouped by cubes of ``size`` m: each group's bounding ball (centre, radius)
    and its ball indices (B, K), short groups padded with their last ball."""
    inv = _cells(centres, size)
    order = np.argsort(inv, kind="stable")
    counts = np.bincount(inv)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    k = int(counts.max())
    offs = np.minimum(np.arange(k)[None], counts[:, None] - 1)  # repeat the last: padding
    balls = order[starts[:, None] + offs]
    lo = (centres[balls] - radii[balls][..., None]).min(axis=1)
    hi = (centres[balls] + radii[balls][..., None]).max(axis=1)
    mid = 0.5 * (lo + hi)
    reach = np.linalg.norm(centres[balls] - mid[:, None], axis=2) + radii[balls]
    return mid, reach.max(axis=1) * (1.0 + 1e-12) + 1e-12, balls


def _cells(p: NDArray[np.float64], size: float) -> NDArray[np.int64]:
    """Index (N,) of the cube of ``size`` m that holds each point, numbered 0, 1, ..."""
    keys = np.floor(p / size).astype(np.int64)
    keys -= keys.min(axis=0)
    span = keys.max(axis=0) + 1
    flat = (keys[:, 0] * span[1] + keys[:, 1]) * span[2] + keys[:, 2]
    return np.unique(flat, return_inverse=True)[1].reshape(-1)


def _radii(p: NDArray[np.float64], inv: NDArray[np.int64], centres: NDArray[np.float64],
           m: int) -> NDArray[np.float64]:
    """Distance from each voxel's centre to its farthest point (m,)."""
    out = np.zeros(m)
    np.maximum.at(out, inv, np.sqrt(np.sum((p - centres[inv]) ** 2, axis=1)))
    return out


def _signed_distance(kind: str, half: NDArray[np.float64], local: NDArray[np.float64]
                     ) -> NDArray[np.float64]:
    """Signed distance (P, K) of points ``local`` (P, K, 3), each row in its shape's frame,
    to shapes of ``kind`` with ``half`` (P, 3): box half sizes, else (radius, half length,
    0)."""
    if kind == "box":
        q = np.abs(local)
        q -= half[:, None, :]
        inside = np.minimum(q.max(axis=-1), 0.0)
        np.maximum(q, 0.0, out=q)
        q *= q
        return np.sqrt(q[..., 0] + q[..., 1] + q[..., 2]) + inside
    x, y, z = local[..., 0], local[..., 1], local[..., 2]
    r, hl = half[:, None, 0], half[:, None, 1]
    if kind == "sphere":
        return np.sqrt(x * x + y * y + z * z) - r
    if kind == "capsule":
        dz = z - np.clip(z, -hl, hl)
        return np.sqrt(x * x + y * y + dz * dz) - r
    dr, dz = np.sqrt(x * x + y * y) - r, np.abs(z) - hl
    out = np.sqrt(np.maximum(dr, 0.0) ** 2 + np.maximum(dz, 0.0) ** 2)
    return out + np.minimum(np.maximum(dr, dz), 0.0)


def _shape_distance(kinds: NDArray[np.int64], half: NDArray[np.float64],
                    R: NDArray[np.float64], t: NDArray[np.float64],
                    points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Signed distance (P, K) of ``points`` (P, K, 3), base frame, to shape ``p`` of the
    kinds (P,), half sizes (P, 3) and poses ``R`` (P, 3, 3), ``t`` (P, 3) for each row."""
    local = np.matmul(points - t[:, None], R)  # (points - t) @ R: in each shape's frame
    out = np.empty(local.shape[:2])
    for code in np.unique(kinds):
        m = kinds == code
        out[m] = _signed_distance(_KINDS[code], half[m], local[m])
    return out


def _ball_clearance(ob: PointObstacle, kinds: NDArray[np.int64], half: NDArray[np.float64],
                    R: NDArray[np.float64], t: NDArray[np.float64],
                    sel: NDArray[np.int64], horizon: float) -> NDArray[np.float64]:
    """Clearance (len(sel),) of the pairs ``sel`` to the balls of ``ob``: exact signed
    distances to the balls of the blocks whose bound (the shape's signed distance to the
    block's centre minus its radius) is within ``horizon``, that bound for the others (a
    lower bound above it)."""
    lb = _shape_distance(kinds[sel], half[sel], R[sel], t[sel],
                         np.broadcast_to(ob.block_centres, (sel.size,) + ob.block_centres.shape))
    lb -= ob.block_radii
    pi, bi = np.nonzero(lb <= horizon)
    if pi.size:
        rows, balls = sel[pi], ob.block_balls[bi]  # balls (S, K)
        exact = _shape_distance(kinds[rows], half[rows], R[rows], t[rows], ob.centres[balls])
        lb[pi, bi] = (exact - ob.radii[balls]).min(axis=1)
    return lb.min(axis=1)


def _check_poses(poses: ArrayLike, n_shapes: int) -> NDArray[np.float64]:
    P = np.asarray(poses, dtype=float)
    if P.ndim != 4 or P.shape[1:] != (n_shapes, 4, 4):
        raise InvalidInput(f"poses must be (N, {n_shapes}, 4, 4), one pose per shape, got shape "
                           f"{P.shape}")
    if not np.all(np.isfinite(P)):
        raise InvalidInput("poses contain NaN or inf")
    return P


class Obstacles:
    """A set of :class:`PointObstacle` (base frame) and the clearances to them."""

    def __init__(self, items: Sequence[PointObstacle] = ()) -> None:
        items = tuple(items)
        for ob in items:
            if not isinstance(ob, PointObstacle):
                raise InvalidInput(f"obstacles must be PointObstacle, got {type(ob).__name__}")
        self.items = items

    def __len__(self) -> int:
        return len(self.items)

    def __repr__(self) -> str:
        return f"Obstacles({list(self.names)})"

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(ob.name for ob in self.items)

    @property
    def error_bound(self) -> float:
        """Largest :attr:`PointObstacle.error_bound` (m), 0 without obstacles."""
        return max((ob.error_bound for ob in self.items), default=0.0)

    def name(self, j: int) -> str:
        """Name of obstacle ``j`` ("" for -1, no obstacle)."""
        return self.items[j].name if j >= 0 else ""

    def _pairs(self, kinds: NDArray[np.int64], half: NDArray[np.float64],
               bound: NDArray[np.float64], R: NDArray[np.float64], t: NDArray[np.float64],
               horizon: float) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """Clearance (P,) of shapes (kind index, half sizes, bounding radius) at rotations
        ``R`` (P, 3, 3) and centres ``t`` (P, 3), and the nearest obstacle (-1: none)."""
        D = np.full(t.shape[0], np.inf)
        J = np.full(t.shape[0], -1, dtype=np.int64)
        for j, ob in enumerate(self.items):
            # a lower bound per pair: the shape's bounding sphere to the obstacle's box
            gap = np.sqrt(np.sum(np.maximum(np.maximum(ob.lower - t, t - ob.upper), 0.0) ** 2,
                                 axis=1)) - bound
            far = (gap > horizon) & (gap < D)
            D[far], J[far] = gap[far], j
            near = np.flatnonzero((gap <= horizon) & (gap < D))
            step = max(1, _CHUNK // ob.block_radii.size)
            for s in range(0, near.size, step):
                d = _ball_clearance(ob, kinds, half, R, t, near[s:s + step], horizon)
                better = d < D[near[s:s + step]]
                sel = near[s:s + step][better]
                D[sel], J[sel] = d[better], j
        return D, J

    def shape_clearances(self, shapes: Sequence[Shape], poses: ArrayLike,
                         horizon: float = HORIZON
                         ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """Clearance (m) of every shape at every pose (N, S, 4, 4), base frame, to the nearest
        obstacle, (N, S), and that obstacle's index (-1 without obstacles); values above
        ``horizon`` are lower bounds."""
        shapes = tuple(shapes)
        P = _check_poses(poses, len(shapes))
        N, S = P.shape[:2]
        kinds = np.tile([_KINDS.index(s.kind) for s in shapes], N)
        half = np.tile(np.stack([s.half for s in shapes]), (N, 1)) if S else np.zeros((0, 3))
        bound = np.tile([s.radius for s in shapes], N)
        D, J = self._pairs(kinds, half, bound, P[..., :3, :3].reshape(-1, 3, 3),
                           P[..., :3, 3].reshape(-1, 3), horizon)
        return D.reshape(N, S), J.reshape(N, S)

    def clearance(self, shapes: Sequence[Shape], poses: ArrayLike,
                  mask: NDArray[np.bool_] | None = None, horizon: float = HORIZON
                  ) -> tuple[float, int, int, int]:
        """Smallest clearance (m) of the shapes selected by ``mask`` (S,) over the poses
        (N, S, 4, 4) with (pose index, shape index, obstacle index); ``(inf, -1, -1, -1)``
        when nothing is selected or there are no obstacles."""
        shapes = tuple(shapes)
        P = _check_poses(poses, len(shapes))
        sel = np.arange(len(shapes)) if mask is None else np.flatnonzero(mask)
        if sel.size == 0 or P.shape[0] == 0 or not self.items:
            return math.inf, -1, -1, -1
        D, J = self.shape_clearances(tuple(shapes[k] for k in sel), P[:, sel], horizon)
        i, j = np.unravel_index(int(np.argmin(D)), D.shape)
        return float(D[i, j]), int(i), int(sel[j]), int(J[i, j])

    def box_clearances(self, frames: ArrayLike, extents: ArrayLike, horizon: float = HORIZON
                       ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """Clearance (m) of oriented boxes with poses ``frames`` (N, 4, 4, base frame, origin
        at the centre) and full ``extents`` ((3,) or (N, 3), m) to the nearest obstacle, (N,),
        and its index (-1 without obstacles); values above ``horizon`` are lower bounds."""
        F = np.asarray(frames, dtype=float)
        if F.ndim != 3 or F.shape[1:] != (4, 4) or not np.all(np.isfinite(F)):
            raise InvalidInput(f"frames must be a finite (N, 4, 4) array of poses, got shape "
                               f"{F.shape}")
        e = np.broadcast_to(np.asarray(extents, dtype=float), (F.shape[0], 3)) \
            if np.shape(extents) in ((3,), (F.shape[0], 3)) else None
        if e is None or not np.all(np.isfinite(e)) or not np.all(e > 0):
            raise InvalidInput(f"extents must be (3,) or ({F.shape[0]}, 3) sizes > 0 (m), got "
                               f"{np.asarray(extents).tolist()}")
        half = 0.5 * e
        kinds = np.zeros(F.shape[0], dtype=np.int64)
        return self._pairs(kinds, half, np.sqrt(np.sum(half ** 2, axis=1)), F[:, :3, :3],
                           F[:, :3, 3], horizon)


def as_obstacles(obstacles: Any) -> Obstacles:
    """``obstacles`` as :class:`Obstacles`: itself, None (none), or a sequence of
    :class:`PointObstacle`."""
    if isinstance(obstacles, Obstacles):
        return obstacles
    if obstacles is None:
        return Obstacles()
    if isinstance(obstacles, PointObstacle):
        return Obstacles((obstacles,))
    if isinstance(obstacles, (list, tuple)):
        return Obstacles(obstacles)
    raise InvalidInput(f"obstacles must be an Obstacles, a sequence of PointObstacle or None, "
                       f"got {type(obstacles).__name__}")


def object_name(index: int, extents: ArrayLike) -> str:
    """A report's name of object ``index`` of a scene, with its box's sizes (m)."""
    e = np.asarray(extents, dtype=float)
    return f"object {index} ({e[0]:.2f} x {e[1]:.2f} x {e[2]:.2f} m)"


def _is_target(obj: Any, target: Any) -> bool:
    if target is None:
        return False
    if obj is target:
        return True
    a, b = getattr(obj, "indices", None), getattr(target, "indices", None)
    if a is not None and b is not None:
        return bool(np.array_equal(np.asarray(a), np.asarray(b)))
    return bool(np.allclose(np.asarray(obj.frame, float), np.asarray(target.frame, float))
                and np.allclose(np.asarray(obj.extents, float),
                                np.asarray(target.extents, float)))


def _scene_to_base(scene: Any, camera_pose: ArrayLike | None) -> NDArray[np.float64] | None:
    """The transform from the scene's frame to the base frame (None: already base)."""
    frame = getattr(scene, "frame", "base")
    if frame not in ("base", "camera"):
        raise InvalidInput(f"scene.frame must be 'base' or 'camera', got {frame!r}")
    if frame == "camera" and camera_pose is None:
        raise InvalidInput("the scene is in the camera frame: pass camera_pose (4x4 pose of the "
                           "camera optical frame in the base frame)")
    if frame == "base" and camera_pose is not None:
        raise InvalidInput("the scene is already in the base frame; camera_pose must be None")
    return None if camera_pose is None else check_pose(camera_pose, "camera_pose")


def _to_base(points: NDArray[np.float64], T: NDArray[np.float64] | None) -> NDArray[np.float64]:
    return points if T is None else points @ T[:3, :3].T + T[:3, 3]


def unexplained_points(cloud: Any, scene: Any, target: Any = None, *,
                       min_height: float = MIN_HEIGHT, max_height: float = MAX_HEIGHT,
                       target_pad: float = TARGET_PAD) -> NDArray[np.float64]:
    """Points (K, 3) of ``cloud`` (the one ``scene`` was perceived in, same frame) above the
    table: between ``min_height`` and ``max_height`` m above the scene's table plane and over
    its top (the rectangle of the plane's inliers, :func:`~optgrasp.perception.table.table_box`;
    what stands beside the table, the robot's own body included, is not on it), that belong to
    none of its objects and lie farther than ``target_pad`` m from ``target``'s box (its
    leftovers); in the scene's frame."""
    for name, v in (("min_height", min_height), ("max_height", max_height),
                    ("target_pad", target_pad)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                or v < 0:
            raise InvalidInput(f"{name} must be a finite length >= 0 (m), got {v!r}")
    if max_height <= min_height:
        raise InvalidInput(f"max_height {max_height!r} m must exceed min_height {min_height!r} m")
    if getattr(cloud, "frame", None) != getattr(scene, "frame", "base"):
        raise InvalidInput(f"cloud frame {getattr(cloud, 'frame', None)!r} differs from the "
                           f"scene's {getattr(scene, 'frame', 'base')!r}")
    flat = np.asarray(cloud.points).reshape(-1, 3)
    height = np.asarray(scene.plane.signed_distance(flat), dtype=float)
    keep = np.isfinite(height) & (height >= min_height) & (height <= max_height)
    keep[keep] = over_table(scene.plane, cloud, flat[keep])
    for o in scene.objects:
        keep[np.asarray(o.indices)] = False
    pts = flat[keep].astype(float)
    if target is not None and pts.size:
        box = as_box((np.asarray(target.frame, float), np.asarray(target.extents, float)),
                     "target")
        pts = pts[box_point_distance(box, pts) > target_pad]
    return pts


def scene_obstacles(scene: Any, cloud: Any = None, target: Any = None, *,
                    camera_pose: ArrayLike | None = None, voxel: float = VOXEL,
                    min_height: float = MIN_HEIGHT, max_height: float = MAX_HEIGHT,
                    target_pad: float = TARGET_PAD) -> Obstacles:
    """The obstacles of a perceived ``scene`` around ``target`` (one of its objects, or None)
    in the base frame: every other object (named by :func:`object_name`) and, given the
    ``cloud`` it was perceived in, its "unexplained points" (:func:`unexplained_points`).
    A camera-frame scene needs ``camera_pose`` (4x4 camera optical frame in the base frame)."""
    if not hasattr(scene, "objects") or not hasattr(scene, "plane"):
        raise InvalidInput(f"scene must be a Scene (with .plane and .objects), got "
                           f"{type(scene).__name__}")
    T = _scene_to_base(scene, camera_pose)
    items = []
    for i, o in enumerate(scene.objects):
        if _is_target(o, target):
            continue
        pts = _check_points(o.points, f"object {i} points")
        items.append(voxelise(_to_base(pts, T), voxel, object_name(i, o.extents)))
    if cloud is not None:
        pts = unexplained_points(cloud, scene, target, min_height=min_height,
                                 max_height=max_height, target_pad=target_pad)
        if pts.size:
            items.append(voxelise(_to_base(pts, T), voxel,
                                  f"unexplained points ({pts.shape[0]} points)"))
    return Obstacles(items)


def box_obstacle(box: BoxObstacle | Any, voxel: float = VOXEL, name: str = "box"
                 ) -> PointObstacle:
    """A solid box (``.frame``/``.extents`` or a tuple, base frame) as a
    :class:`PointObstacle`: a grid of points no farther than ``voxel`` apart over its
    surface and inside, e.g. a known object in a test or a simulated scene."""
    b = as_box(box, name)
    n = np.maximum(np.ceil(b.extents / voxel).astype(int) + 1, 2)
    axes = [np.linspace(-h, h, k) for h, k in zip(b.half, n, strict=True)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return voxelise(grid @ b.frame[:3, :3].T + b.frame[:3, 3], voxel, name)
