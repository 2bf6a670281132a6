"""Multi-view fusion: register several views of the table with KISS-ICP and merge them.

Each view is a camera-frame cloud with an initial guess of its pose in the
base frame (from the head kinematics). The first view seeds a voxel hash map;
every next view is aligned to the map by KISS-ICP's point-to-point ICP with a
robust kernel (coarse), refined by a point-to-plane Gauss-Newton ICP, then
added to the map. On table scenes point-to-point ICP alone barely moves the
view along the table (measured: a 9 mm, 0.7 deg error stays above 6 mm after
500 iterations, even registering a view onto itself), hence the refinement;
the table is sampled sparsely and the objects densely in the registration
source. KISS-ICP's defaults are for 100 m LiDAR scans; the settings here suit
a 0.4-3 m RGB-D sensor.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from optgrasp.errors import InvalidInput, NoTableFound
from optgrasp.perception.cloud import PointCloud, check_pose
from optgrasp.perception.plane import Plane, find_table
from optgrasp.poses import pose_errors


@dataclass(frozen=True)
class FusionSettings:
    """Distances in metres.

    ``sigmas``: the ICP passes' kernel widths (correspondences up to 3 sigma).
    """

    voxel_size: float = 0.01
    min_range: float = 0.4
    max_range: float = 3.0
    max_points_per_voxel: int = 40
    map_resolution: float = 0.0
    source_voxel: float = 0.01
    table_voxel: float = 0.05
    map_voxel: float = 0.005
    level_on_table: bool = True
    sigmas: tuple[float, ...] = (0.02, 0.006, 0.003)
    max_iterations: int = 10
    convergence: float = 1e-5
    threads: int = 1

    def __post_init__(self) -> None:
        if not (self.voxel_size > 0 and 0 <= self.min_range < self.max_range):
            raise InvalidInput(
                f"need voxel_size > 0 and 0 <= min_range < max_range, got {self.voxel_size}, "
                f"{self.min_range}, {self.max_range}"
            )
        if not self.sigmas or min(self.sigmas) <= 0:
            raise InvalidInput(f"sigmas must be positive kernel widths, got {self.sigmas!r}")


@dataclass(frozen=True, eq=False)
class FusedViews:
    """The merged cloud (base frame, unorganized) and, per view, the refined pose and fit.

    ``residuals`` are the median distances (m) from each registered view's
    points to the map built from the previous views (0 for the first view);
    ``overlaps`` the share of those points within 3 * the last sigma of it;
    ``initial_*`` the same at the initial guesses.
    """

    cloud: PointCloud
    poses: tuple[np.ndarray, ...]
    corrections: tuple[np.ndarray, ...]
    residuals: tuple[float, ...]
    overlaps: tuple[float, ...]
    initial_residuals: tuple[float, ...]
    initial_overlaps: tuple[float, ...]
    time_s: float
    settings: FusionSettings = field(default_factory=FusionSettings)


def _kiss():
    from kiss_icp.pybind import kiss_icp_pybind

    return kiss_icp_pybind


def _view_points(cloud: PointCloud,
                 s: FusionSettings) -> tuple[np.ndarray, np.ndarray, Plane | None]:
    """Valid points within the sensor's range (camera frame, float64 (N, 3)), which lie on the
    table, the table."""
    idx = cloud.valid_indices
    pts = cloud.flat[idx].astype(np.float64)
    r = np.linalg.norm(pts, axis=1)
    keep = (r >= s.min_range) & (r <= s.max_range)
    try:
        plane = find_table(cloud)
        on_table = plane.inliers.reshape(-1)[idx]
    except NoTableFound:
        plane, on_table = None, np.zeros(idx.size, dtype=bool)
    return pts[keep], on_table[keep], plane


def _level_on_table(T: np.ndarray, plane: Plane, ref_normal: np.ndarray,
                    ref_offset: float) -> np.ndarray:
    """Correct a view pose so that its table plane coincides with the reference table (base frame).

    Fixes the two tilts about the table and the height exactly (rotating about
    the camera centre), leaving the in-plane motion to ICP.
    """
    n = T[:3, :3] @ plane.normal
    axis = np.cross(n, ref_normal)
    s, c = np.linalg.norm(axis), float(n @ ref_normal)
    out = T.copy()
    if s > 1e-12:
        out[:3, :3] = _so3_exp(axis / s * np.arctan2(s, c)) @ T[:3, :3]
    out[:3, 3] += (plane.offset - ref_offset - ref_normal @ out[:3, 3]) * ref_normal
    return out


def _downsample(points: np.ndarray, voxel: float) -> np.ndarray:
    k = _kiss()
    return np.asarray(k._voxel_down_sample(k._Vector3dVector(points), voxel))


def _transform(T: np.ndarray, p: np.ndarray) -> np.ndarray:
    return p @ T[:3, :3].T + T[:3, 3]


def _normals(tree: cKDTree, points: np.ndarray, k: int = 30) -> np.ndarray:
    """Unit normals at ``points`` from the PCA of their k nearest neighbours in ``tree``."""
    _, nb = tree.query(points, k=k)
    nbp = tree.data[nb]
    q = nbp - nbp.mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", q, q)
    return np.linalg.eigh(cov)[1][:, :, 0]


def _so3_exp(w: np.ndarray) -> np.ndarray:
    theta = np.linalg.norm(w)
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    if theta < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + np.sin(theta) / theta * K + (1 - np.cos(theta)) / theta**2 * K @ K


def refine_point_to_plane(source: np.ndarray, target: np.ndarray, pose: np.ndarray,
                          sigmas: Sequence[float], iterations: int = 30,
                          tol: float = 1e-5) -> np.ndarray:
    """Gauss-Newton point-to-plane ICP with a Geman-McClure kernel, one pass per width in
    ``sigmas`` (m).

    ``source`` (view frame) is moved by ``pose`` onto ``target`` (map frame);
    returns the refined pose. Target normals come from the PCA of 30
    neighbours and are computed only for the target points that get matched.
    """
    tree = cKDTree(target)
    normals = np.full(target.shape, np.nan)
    pose = pose.copy()
    for sigma in sigmas:
        for _ in range(iterations):
            p = _transform(pose, source)
            d, j = tree.query(p, distance_upper_bound=3 * sigma)
            ok = np.isfinite(d)
            if np.count_nonzero(ok) < 6:
                break
            p, j = p[ok], j[ok]
            todo = np.unique(j[np.isnan(normals[j, 0])])
            if todo.size:
                normals[todo] = _normals(tree, target[todo])
            n = normals[j]
            r = np.einsum("ij,ij->i", p - target[j], n)
            w = sigma**2 / (sigma**2 + r**2) ** 2
            J = np.hstack([np.cross(p, n), n])
            x = np.linalg.solve(J.T @ (J * w[:, None]) + 1e-9 * np.eye(6), -J.T @ (w * r))
            step = np.eye(4)
            step[:3, :3] = _so3_exp(x[:3])
            step[:3, 3] = x[3:]
            pose = step @ pose
            if np.linalg.norm(x) < tol:
                break
    return pose


def fuse_views(
    clouds: Sequence[PointCloud],
    initial_poses: Sequence[np.ndarray] | None = None,
    settings: FusionSettings = FusionSettings(),
) -> FusedViews:
    """Register camera-frame ``clouds`` into the base frame and merge them.

    ``initial_poses[i]`` is the 4x4 guess of view i's optical frame in the base
    frame (identity for all when None: the first view is then the reference).
    The first view's pose is kept as given.
    """
    t0 = time.perf_counter()
    clouds, guesses = _check_views(clouds, initial_poses)

    k = _kiss()
    vmap = k._VoxelHashMap(voxel_size=settings.voxel_size, max_distance=1e3,
                           max_points_per_voxel=settings.max_points_per_voxel)
    icp = k._Registration(max_num_iterations=settings.max_iterations,
                          convergence_criterion=settings.convergence,
                          max_num_threads=settings.threads)
    poses, corrections, residuals, overlaps, merged = [], [], [], [], []
    initial_residuals: list[float] = []
    ref_normal, ref_offset = None, 0.0
    initial_overlaps: list[float] = []
    for i, (cloud, guess) in enumerate(zip(clouds, guesses, strict=True)):
        pts, on_table, plane = _view_points(cloud, settings)
        if pts.shape[0] < 100:
            raise InvalidInput(f"view {i} has only {pts.shape[0]} valid points in range "
                               f"[{settings.min_range}, {settings.max_range}] m")
        dense = _downsample(pts, settings.map_resolution) if settings.map_resolution > 0 else pts
        pose = guess
        if i == 0 and plane is not None:
            ref_normal = guess[:3, :3] @ plane.normal
            ref_offset = plane.offset - ref_normal @ guess[:3, 3]
        if i > 0 and plane is not None and ref_normal is not None and settings.level_on_table:
            pose = _level_on_table(pose, plane, ref_normal, ref_offset)
        if i > 0:
            # the table would dominate a point-to-point fit and let the view slide along it:
            # it is sampled sparsely, the objects densely
            source = k._Vector3dVector(np.vstack([
                _downsample(pts[~on_table], settings.source_voxel),
                _downsample(pts[on_table], settings.table_voxel),
            ]))
            if settings.max_iterations > 0:
                pose = np.asarray(icp._align_points_to_map(
                    points=source, voxel_map=vmap, initial_guess=pose,
                    max_correspondance_distance=3 * settings.sigmas[0], kernel=settings.sigmas[0]))
            target = _downsample(np.asarray(vmap._point_cloud()), settings.map_voxel)
            src = np.vstack([_downsample(pts[~on_table], settings.source_voxel),
                             _downsample(pts[on_table], 0.5 * settings.table_voxel)])
            pose = refine_point_to_plane(src, target, pose, settings.sigmas)
            tree = cKDTree(np.asarray(vmap._point_cloud()))
            probe = dense[:: max(1, dense.shape[0] // 5000)]
            for T, res, ov in ((pose, residuals, overlaps),
                               (guess, initial_residuals, initial_overlaps)):
                r, o = _fit_quality(tree, _transform(T, probe), 3 * settings.sigmas[-1])
                res.append(r)
                ov.append(o)
        else:
            residuals.append(0.0)
            overlaps.append(1.0)
            initial_residuals.append(0.0)
            initial_overlaps.append(1.0)
        vmap._update(k._Vector3dVector(dense), pose)
        merged.append(_transform(pose, dense))
        poses.append(pose)
        corrections.append(pose @ np.linalg.inv(guess))
    fused = _downsample(np.vstack(merged), 0.5 * settings.voxel_size).astype(np.float32)
    return FusedViews(
        cloud=PointCloud(fused, frame="base"),
        poses=tuple(poses), corrections=tuple(corrections),
        residuals=tuple(residuals), overlaps=tuple(overlaps),
        initial_residuals=tuple(initial_residuals), initial_overlaps=tuple(initial_overlaps),
        time_s=time.perf_counter() - t0, settings=settings,
    )


def _check_views(clouds, initial_poses) -> tuple[list[PointCloud], list[np.ndarray]]:
    """The camera-frame views and their checked initial poses (identity when None)."""
    clouds = list(clouds)
    if len(clouds) < 1:
        raise InvalidInput("fuse_views needs at least one view")
    for i, c in enumerate(clouds):
        if not isinstance(c, PointCloud):
            raise InvalidInput(f"view {i} must be a PointCloud, got {type(c).__name__}")
        if c.frame != "camera":
            raise InvalidInput(f"view {i} must be in the camera frame, got {c.frame!r}")
    if initial_poses is None:
        initial_poses = [np.eye(4)] * len(clouds)
    if len(initial_poses) != len(clouds):
        raise InvalidInput(f"{len(initial_poses)} initial poses for {len(clouds)} views")
    return clouds, [check_pose(T, f"initial_poses[{i}]") for i, T in enumerate(initial_poses)]


def _fit_quality(tree: cKDTree, points: np.ndarray, reach: float) -> tuple[float, float]:
    """Median distance (m) of ``points`` to the map within ``reach`` (inf when none is) and
    the share of them within it."""
    d, _ = tree.query(points)
    near = d < reach
    return (float(np.median(d[near])) if near.any() else float("inf")), float(near.mean())


def pose_error(T_est: np.ndarray, T_true: np.ndarray) -> tuple[float, float]:
    """Translation (m) and rotation (rad) difference of two 4x4 poses
    (:func:`optgrasp.poses.pose_errors`)."""
    return pose_errors(T_est, T_true)
