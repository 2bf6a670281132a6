"""Workspace characterisation: where the tool point can go, and with which approach.

Monte Carlo sampling of configurations within the joint limits gives tool
poses; their positions fill a voxel map in the robot's base frame (metres).
Besides the map of every reachable position (``"any"``) two grasp maps keep
only the samples whose approach axis (tool z) lies within a cone around
straight down (``"top_down"``) or around the horizontal plane (``"side"``): a
point reachable only with the wrong hand orientation is useless for grasping.
``is_reachable`` is an O(1) lookup per point.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgrasp.errors import InvalidInput

KINDS = ("any", "top_down", "side")
#: bounds of the work a map may take: samples, the smallest voxel edge (m), and the
#: memory of its three boolean grids (bytes)
MAX_SAMPLES = 100_000_000
MIN_VOXEL = 0.005
MAX_GRID_BYTES = 2**29


@dataclass(frozen=True)
class Workspace:
    """Voxel maps of reachable tool positions in the base frame.

    ``origin`` is the corner of voxel (0, 0, 0) (m), ``voxel`` the edge (m),
    ``maps[kind]`` a boolean ``(nx, ny, nz)`` occupancy grid per kind in
    :data:`KINDS`. ``cone_deg`` is the half-angle of the grasp cones.
    """

    origin: NDArray[np.float64]
    voxel: float
    maps: dict[str, NDArray[np.bool_]]
    n_samples: int
    cone_deg: float
    seed: int | None
    time_s: float
    robot: str = ""
    info: dict = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.maps["any"].shape

    def _map(self, kind: str) -> NDArray[np.bool_]:
        try:
            return self.maps[kind]
        except KeyError:
            raise InvalidInput(f"unknown workspace kind {kind!r}; kinds: {', '.join(KINDS)}") \
                from None

    def volume(self, kind: str = "any") -> float:
        """Volume (m^3) of the voxels of ``kind`` that some sample reached."""
        return float(self._map(kind).sum()) * self.voxel**3

    def is_reachable(self, points: ArrayLike, kind: str = "any") -> bool | NDArray[np.bool_]:
        """Whether the voxel of each point (base frame, m) was reached; a bool for one point
        ``(3,)``, a boolean array for ``(..., 3)``. Points outside the grid are unreachable."""
        grid = self._map(kind)
        p = np.asarray(points, dtype=float)
        if p.shape[-1:] != (3,):
            raise InvalidInput(f"points must have shape (..., 3), got {p.shape}")
        finite = np.all(np.isfinite(p), axis=-1)
        rel = np.where(finite[..., None], (p - self.origin) / self.voxel, -1.0)
        idx = np.floor(rel).astype(np.int64)
        inside = finite & np.all((idx >= 0) & (idx < grid.shape), axis=-1)
        idx = np.where(inside[..., None], idx, 0)
        out = inside & grid[idx[..., 0], idx[..., 1], idx[..., 2]]
        return bool(out) if out.ndim == 0 else out

    def dilated(self, voxels: int = 1) -> Workspace:
        """A copy whose maps grow by ``voxels`` in every direction (26-neighbourhood):
        a conservative map for rejecting targets, since sampling leaves holes at the border."""
        from scipy.ndimage import binary_dilation

        if voxels < 0:
            raise InvalidInput(f"dilation must be >= 0 voxels, got {voxels}")
        if voxels == 0:
            return self
        st = np.ones((3, 3, 3), bool)
        maps = {k: binary_dilation(m, structure=st, iterations=voxels)
                for k, m in self.maps.items()}
        return Workspace(self.origin, self.voxel, maps, self.n_samples, self.cone_deg, self.seed,
                         self.time_s, self.robot, {**self.info, "dilated": voxels})

    def centers(self, kind: str = "any") -> NDArray[np.float64]:
        """Centres (m) of the reached voxels of ``kind``, shape ``(N, 3)``."""
        return self.origin + (np.argwhere(self._map(kind)) + 0.5) * self.voxel

    def save(self, path: str | Path) -> None:
        """Write the maps and their settings to an ``.npz`` file."""
        np.savez_compressed(
            path, origin=self.origin, voxel=self.voxel, n_samples=self.n_samples,
            cone_deg=self.cone_deg, seed=-1 if self.seed is None else self.seed,
            time_s=self.time_s, robot=self.robot, **{f"map_{k}": m for k, m in self.maps.items()},
        )

    @classmethod
    def load(cls, path: str | Path) -> Workspace:
        """Read a map written by :meth:`save`."""
        try:
            with np.load(path) as f:
                maps = {k: f[f"map_{k}"].astype(bool) for k in KINDS}
                seed = int(f["seed"])
                return cls(f["origin"].astype(float), float(f["voxel"]), maps, int(f["n_samples"]),
                           float(f["cone_deg"]), None if seed < 0 else seed, float(f["time_s"]),
                           str(f["robot"]))
        except (OSError, KeyError, ValueError) as exc:
            raise InvalidInput(f"{str(path)!r} is not a workspace map: {exc}") from exc


def build_workspace(
    robot,
    n_samples: int = 1_000_000,
    voxel: float = 0.03,
    cone_deg: float = 30.0,
    seed: int | None = 0,
    chunk: int = 100_000,
    progress: Callable[[int, int], None] | None = None,
) -> Workspace:
    """Sample ``n_samples`` configurations uniformly within ``robot``'s limits and map the
    tool positions into voxels of edge ``voxel`` (m) in the base frame.

    ``progress(done, total)`` is called after each chunk of samples.
    """
    if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)) \
            or not 1 <= n_samples <= MAX_SAMPLES:
        raise InvalidInput(f"n_samples must be an integer in [1, {MAX_SAMPLES:,}], "
                           f"got {n_samples!r}")
    if not (isinstance(voxel, (int, float, np.floating)) and np.isfinite(voxel)
            and MIN_VOXEL <= voxel <= 1.0):
        raise InvalidInput(f"voxel must be a length in [{MIN_VOXEL}, 1] m, got {voxel!r}")
    if not (isinstance(cone_deg, (int, float, np.floating)) and 0 < cone_deg <= 90):
        raise InvalidInput(f"cone_deg must be in (0, 90], got {cone_deg!r}")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))
                             or seed < 0):
        raise InvalidInput(f"seed must be an integer >= 0 or None, got {seed!r}")
    chain = robot.chain
    centre, reach = _reach_sphere(chain)
    side = int(np.ceil((2 * reach + 2 * voxel) / voxel))
    need = len(KINDS) * side**3
    if need > MAX_GRID_BYTES:
        smallest = (2 * reach) / (round((MAX_GRID_BYTES / len(KINDS)) ** (1 / 3)) - 2)
        raise InvalidInput(f"voxel {voxel!r} m would need {need / 2**30:.1f} GiB of maps for a "
                           f"reach of {reach:.2f} m (at most {MAX_GRID_BYTES / 2**20:.0f} MiB): "
                           f"use voxel >= {smallest:.4f} m")
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    origin = centre - reach - voxel
    shape = (side,) * 3
    maps = {k: np.zeros(shape, bool) for k in KINDS}
    cos_cone, sin_cone = np.cos(np.radians(cone_deg)), np.sin(np.radians(cone_deg))
    done = 0
    while done < n_samples:
        m = min(chunk, n_samples - done)
        T = chain.fk(rng.uniform(robot.lower, robot.upper, size=(m, robot.nq)))
        idx = np.floor((T[:, :3, 3] - origin) / voxel).astype(np.int64)
        approach_z = T[:, 2, 2]
        for kind, keep in (("any", None), ("top_down", -approach_z >= cos_cone),
                           ("side", np.abs(approach_z) <= sin_cone)):
            sel = idx if keep is None else idx[keep]
            maps[kind][sel[:, 0], sel[:, 1], sel[:, 2]] = True
        done += m
        if progress is not None:
            progress(done, n_samples)
    return Workspace(origin, float(voxel), maps, int(n_samples), float(cone_deg), seed,
                     time.perf_counter() - t0, getattr(robot, "name", ""))


def _reach_sphere(chain) -> tuple[NDArray[np.float64], float]:
    """Centre (first joint, base frame) and an upper bound of the tool's distance from it."""
    centre = chain.placements[0][:3, 3]
    reach = float(sum(np.linalg.norm(P[:3, 3]) for P in chain.placements[1:]))
    if "prismatic" in chain.kinds:
        raise InvalidInput("workspace sampling supports revolute chains only")
    return centre, reach


@dataclass(frozen=True)
class TrapezoidPrism:
    """The thesis' reachability prism: y and z ranges, x from ``x_min`` to a rear edge
    that grows linearly from ``x_max_low`` at ``z_low`` to ``x_max_high`` at ``z_high``
    (base frame, m). The source gives five of its bounds and its volume
    (0.0838517 m^3); the sixth, x_min at the top, is taken equal to the bottom one."""

    x_min: float = 0.165837
    x_max_low: float = 0.426291
    x_max_high: float = 0.606291
    y_min: float = -0.57737
    y_max: float = 0.064973
    z_low: float = 0.719878
    z_high: float = 1.09449
    quoted_volume: float = 0.0838517

    @property
    def volume(self) -> float:
        """Volume (m^3) of this prism."""
        w_low = self.x_max_low - self.x_min
        w_high = self.x_max_high - self.x_min
        return 0.5 * (w_low + w_high) * (self.z_high - self.z_low) * (self.y_max - self.y_min)

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Boolean per point ``(..., 3)``: inside the prism."""
        p = np.asarray(points, dtype=float)
        x, y, z = p[..., 0], p[..., 1], p[..., 2]
        s = (z - self.z_low) / (self.z_high - self.z_low)
        x_max = self.x_max_low + s * (self.x_max_high - self.x_max_low)
        return ((y >= self.y_min) & (y <= self.y_max) & (z >= self.z_low) & (z <= self.z_high)
                & (x >= self.x_min) & (x <= x_max))

    def grid(self, step: float = 0.01) -> NDArray[np.float64]:
        """Points on a regular grid (spacing ``step``, m) inside the prism, ``(N, 3)``."""
        xs = np.arange(self.x_min + step / 2, self.x_max_high, step)
        ys = np.arange(self.y_min + step / 2, self.y_max, step)
        zs = np.arange(self.z_low + step / 2, self.z_high, step)
        P = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), axis=-1).reshape(-1, 3)
        return P[self.contains(P)]


THESIS_PRISM = TrapezoidPrism()


def prism_coverage(ws: Workspace, prism: TrapezoidPrism = THESIS_PRISM, kind: str = "any",
                   step: float = 0.01) -> float:
    """Fraction of the prism's volume (sampled on a grid of ``step`` m) that ``ws`` reaches."""
    return float(np.mean(ws.is_reachable(prism.grid(step), kind)))
