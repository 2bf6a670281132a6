"""The table plane: RANSAC with a table prior, and the thesis' Algorithm 1 as a baseline.

A plane is ``n . p + offset = 0`` with a unit normal ``n`` pointing up (toward
the side the camera looks from). ``find_table(cloud)`` works on clouds in the
base frame (up = +z) and in the camera frame (up given by the caller, or
estimated: a head camera looking down at a table sees up roughly along -y).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import ndimage

from optgrasp.errors import InvalidInput, NoTableFound
from optgrasp.perception.cloud import PointCloud
from optgrasp.perception.columns import col_mean
from optgrasp.perception.table import (
    TablePrior,
    choose_table,
    horizontal_planes,
    judge,
    no_table_message,
)

#: Up direction assumed for a camera-frame cloud when the caller gives none.
CAMERA_UP_GUESS = np.array([0.0, -1.0, 0.0])
BASE_UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True, eq=False)
class Plane:
    """A table plane in the cloud's frame; ``inliers`` is shaped like the cloud's grid.

    ``support`` (same shape, or None) marks the inliers in the table's main
    image regions (:func:`main_regions`), the ones that give its extent.
    """

    normal: np.ndarray
    offset: float
    inliers: np.ndarray
    inlier_count: int
    iterations: int
    time_s: float
    method: str
    threshold: float
    frame: str
    settings: dict[str, Any] = field(default_factory=dict)
    support: np.ndarray | None = None

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Height of ``points`` (..., 3) above the plane along its normal, metres."""
        p = np.asarray(points)
        if p.ndim == 2 and p.dtype == np.float32:
            s = dot3(p, self.normal)
            s += np.float32(self.offset)
            return s
        return p @ self.normal.astype(np.float32) + np.float32(self.offset)

    @property
    def point(self) -> np.ndarray:
        """The point of the plane closest to the frame origin."""
        return -self.offset * self.normal


def _check_cloud(cloud: object) -> PointCloud:
    if not isinstance(cloud, PointCloud):
        raise InvalidInput(f"cloud must be a PointCloud, got {type(cloud).__name__}")
    return cloud


def _check_threshold(threshold: float) -> float:
    if not (np.isfinite(threshold) and threshold > 0):
        raise InvalidInput(f"threshold must be a positive distance in metres, got {threshold!r}")
    return float(threshold)


def resolve_up(cloud: PointCloud, up: np.ndarray | None,
               max_tilt_deg: float | None) -> tuple[np.ndarray, float]:
    """Up vector and tilt bound (degrees) of the table prior for this cloud."""
    if up is None:
        up = BASE_UP if cloud.frame == "base" else CAMERA_UP_GUESS
        default_tilt = 15.0 if cloud.frame == "base" else 60.0
    else:
        up = np.asarray(up, dtype=float)
        if up.shape != (3,) or not np.all(np.isfinite(up)) or np.linalg.norm(up) < 1e-9:
            raise InvalidInput(f"up must be a finite non-zero 3-vector, got {up!r}")
        up = up / np.linalg.norm(up)
        default_tilt = 15.0 if cloud.frame == "base" else 25.0
    tilt = default_tilt if max_tilt_deg is None else float(max_tilt_deg)
    if not (0.0 < tilt <= 90.0):
        raise InvalidInput(f"max_tilt_deg must be in (0, 90], got {max_tilt_deg!r}")
    return up, tilt


def _required_iterations(inlier_ratio: np.ndarray, confidence: float) -> np.ndarray:
    """RANSAC's bound: draws needed to pick one all-inlier triple with ``confidence``."""
    w3 = np.clip(inlier_ratio, 1e-9, 1.0 - 1e-9) ** 3
    return np.ceil(math.log(1.0 - confidence) / np.log1p(-w3))


def _normals_from_triples(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals and offsets of planes through triples ``p`` (B, 3, 3); NaN if degenerate."""
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    norm = np.linalg.norm(n, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        n = n / norm[:, None]
    n[norm < 1e-9] = np.nan
    d = -np.einsum("ij,ij->i", n, p[:, 0])
    return n, d


def _refine(points: _Gather, up: np.ndarray, rng: np.random.Generator,
            max_points: int) -> tuple[np.ndarray, float]:
    """Least-squares (SVD) plane through the inlier ``points``, on at most ``max_points`` of
    them."""
    count = points.idx.size
    pick = rng.integers(0, count, max_points) if count > max_points else np.arange(count)
    pts = points.take(pick)
    c = col_mean(pts)
    q = pts - c
    _, vecs = np.linalg.eigh(q.T @ q)  # = the smallest right singular vector of the SVD
    n = vecs[:, 0]
    if n @ up < 0:
        n = -n
    return n, float(-n @ c)


def main_regions(mask_flat: np.ndarray, shape: tuple[int, ...], share: float = 0.25) -> np.ndarray:
    """The inliers that belong to the mask's main regions in the image (organized clouds).

    Connected components on a 4x coarser grid (a cell is set if any of its
    pixels is) count if they have at least
    ``share`` of the largest one's cells; a strip of a wall or of furniture at
    the table's height is a small separate region and would tilt the fit.
    """
    allowed = region_mask(mask_flat, shape, share)
    return mask_flat if allowed is None else (mask_flat.reshape(shape) & allowed).reshape(-1)


def region_mask(mask_flat: np.ndarray, shape: tuple[int, ...],
                share: float = 0.25) -> np.ndarray | None:
    """The pixels (``shape``) of :func:`main_regions`' kept regions, or None when it keeps the
    whole mask."""
    if len(shape) != 2 or shape[0] < 8 or shape[1] < 8:
        return None
    mask = mask_flat.reshape(shape)
    h4, w4 = shape[0] // 4, shape[1] // 4
    coarse = mask[: 4 * h4, : 4 * w4].reshape(h4, 4, w4, 4).any(axis=(1, 3))
    comp, n = ndimage.label(coarse)
    if n < 2:
        return None
    sizes = np.bincount(comp.ravel())
    sizes[0] = 0
    keep = sizes >= share * sizes.max()
    if keep.sum() == n:
        return None
    full = np.ones(shape, dtype=bool)  # rows and columns beyond the coarse grid are kept
    full[: 4 * h4, : 4 * w4] = np.repeat(np.repeat(keep[comp], 4, axis=0), 4, axis=1)
    return full


def dot3(points: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``points @ v`` for (N, 3) float32 points, as three multiply-adds.

    A matrix-vector product this thin gains nothing from BLAS threads and
    loses a lot to them on a busy machine.
    """
    v = np.asarray(v, dtype=np.float32)
    s = points[:, 0] * v[0]
    s += points[:, 1] * v[1]
    s += points[:, 2] * v[2]
    return s


def _distances(flat: np.ndarray | list[np.ndarray], n: np.ndarray, d: float) -> np.ndarray:
    """Signed distances of all points (NaN for invalid ones), float32: of (N, 3) ``flat``, or
    of the points whose x, y and z planes ``flat`` lists (then shaped like them)."""
    if isinstance(flat, list):
        v = np.asarray(n, dtype=np.float32)
        s = flat[0] * v[0]
        s += flat[1] * v[1]
        s += flat[2] * v[2]
    else:
        s = dot3(flat, n)
    s += np.float32(d)
    return s


def ransac_table(
    cloud: PointCloud,
    *,
    threshold: float = 0.01,
    up: np.ndarray | None = None,
    max_tilt_deg: float | None = None,
    height_range: tuple[float, float] | None = None,
    confidence: float = 0.999,
    max_iterations: int = 1000,
    sample_size: int = 2000,
    rescore: int = 3,
    rescore_points: int = 50000,
    refine_points: int = 10000,
    rng: np.random.Generator | int | None = 0,
    table_prior: TablePrior | None = None,
) -> tuple[Plane, np.ndarray]:
    """Table-prior RANSAC; returns the plane and the signed distances of every point.

    Hypotheses (3 points drawn from a random subset of ``sample_size`` valid
    points) that violate the prior (normal more than ``max_tilt_deg`` from
    ``up``; plane height ``-offset`` outside ``height_range``) are discarded.
    ``-offset`` is the plane's height above the frame origin along its normal:
    the table height in the base frame, minus the camera's height above the
    table in the camera frame. Defaults: up = +z and 15 deg in the base frame;
    in the camera frame up = -y and 60 deg (25 deg when ``up`` is given).
    The rest are scored on the subset; drawing stops once the probability of
    having missed a better all-inlier triple is below ``1 - confidence``. The
    ``rescore`` best are re-scored on ``rescore_points`` evenly spread valid
    points, and the winner is refitted by least squares on its inliers.

    With a ``table_prior`` (:mod:`optgrasp.perception.table`) and a cloud in
    the base frame, and no ``height_range``, the search is confined to the
    horizontal plane the prior picks as the table; NoTableFound names the
    band and the planes seen when none qualifies.
    """
    t0 = time.perf_counter()
    cloud = _check_cloud(cloud)
    seen, height_range = _prior_band(cloud, table_prior, height_range)
    threshold = _check_threshold(threshold)
    _check_search(confidence, max_iterations, height_range)
    up, tilt = resolve_up(cloud, up, max_tilt_deg)
    rng = np.random.default_rng(rng)
    flat, valid_idx = cloud.flat, cloud.valid_indices
    n_valid = valid_idx.size
    if n_valid < 3:
        raise NoTableFound(f"no table: the cloud has only {n_valid} valid points (need at least 3)")
    if seen:
        valid_idx = _height_slab(flat, valid_idx, height_range, threshold)
        n_valid = valid_idx.size
    sample = flat[valid_idx[rng.integers(0, n_valid, min(sample_size, max(n_valid, 3)))]]
    sample = sample.astype(np.float64)
    cos_tilt = math.cos(math.radians(tilt))
    top, drawn, accepted = _hypotheses(sample, up, cos_tilt, height_range, threshold,
                                       confidence, max_iterations, rescore, rng)
    if not top or top[0][0] == 0:
        raise NoTableFound(_no_hypothesis_message(drawn, tilt, up, height_range, n_valid))

    n, d, allowed = _best_refitted(cloud, valid_idx, top, up, cos_tilt, threshold, rng,
                                   rescore_points, refine_points)
    s = _distances(flat, n, d)
    inliers = np.abs(s) < threshold
    support = inliers if allowed is None else inliers & allowed.reshape(-1)
    return Plane(
        normal=n,
        offset=d,
        inliers=inliers.reshape(cloud.shape),
        inlier_count=int(np.count_nonzero(inliers)),
        support=support.reshape(cloud.shape),
        iterations=drawn,
        time_s=time.perf_counter() - t0,
        method="ransac",
        threshold=threshold,
        frame=cloud.frame,
        settings={
            "up": up.tolist(), "max_tilt_deg": tilt, "height_range": height_range,
            "confidence": confidence, "max_iterations": int(max_iterations),
            "sample_size": sample_size, "rescore": rescore, "accepted_hypotheses": accepted,
            "table_prior": table_prior, "planes_seen": seen,
        },
    ), s


def _prior_band(cloud: PointCloud, table_prior, height_range):
    """The planes the table prior judged and the height band (m) it confines the search to
    (``height_range`` unchanged when the prior does not apply)."""
    if table_prior is None or cloud.frame != "base" or height_range is not None:
        return [], height_range
    if not isinstance(table_prior, TablePrior):
        raise InvalidInput(f"table_prior must be a TablePrior, got {type(table_prior).__name__}")
    seen = judge(horizontal_planes(cloud, table_prior), table_prior)
    chosen = choose_table(seen, table_prior)
    if chosen is None:
        raise NoTableFound(no_table_message(seen, table_prior))
    return seen, (chosen.height - 0.03, chosen.height + 0.03)


def _height_slab(flat, valid_idx, height_range, threshold):
    """The valid points within the chosen plane's height band (the hypotheses are drawn from
    them: the table may be a small part of the view), or all of them when fewer than 3."""
    z = flat[valid_idx, 2]
    slab = valid_idx[(z > height_range[0] - threshold) & (z < height_range[1] + threshold)]
    return slab if slab.size >= 3 else valid_idx


def _no_hypothesis_message(drawn: int, tilt: float, up, height_range, n_valid: int) -> str:
    return (f"no table: none of {drawn} plane hypotheses is within {tilt:.0f} deg of up "
            f"{np.round(up, 3).tolist()}"
            + ("" if height_range is None else f" at a height in {tuple(height_range)}")
            + f" with any inlier ({n_valid} valid points)")


def _check_search(confidence, max_iterations, height_range) -> None:
    if not (0.0 < confidence < 1.0):
        raise InvalidInput(f"confidence must be in (0, 1), got {confidence!r}")
    if int(max_iterations) < 1:
        raise InvalidInput(f"max_iterations must be >= 1, got {max_iterations!r}")
    if height_range is not None and not (len(height_range) == 2
                                         and height_range[0] < height_range[1]):
        raise InvalidInput(
            f"height_range must be (low, high) with low < high, got {height_range!r}")


def _hypotheses(sample, up, cos_tilt, height_range, threshold, confidence, max_iterations,
                rescore, rng):
    """Adaptive RANSAC over ``sample``: the ``rescore`` best (count, normal, offset) that meet
    the prior, the hypotheses drawn and how many met the prior."""
    m = sample.shape[0]
    batch = 64
    best_count = 0
    top: list[tuple[int, np.ndarray, float]] = []
    drawn = 0
    needed = float(max_iterations)
    accepted = 0
    while drawn < min(needed, max_iterations):
        b = int(min(batch, max_iterations - drawn))
        n, d = _normals_from_triples(sample[rng.integers(0, m, (b, 3))])
        flip = (n @ up) < 0
        n[flip] *= -1.0
        d[flip] *= -1.0
        ok = (n @ up) >= cos_tilt  # False for NaN (degenerate triples)
        if height_range is not None:
            ok &= (-d >= height_range[0]) & (-d <= height_range[1])
        counts = np.zeros(b, dtype=np.int64)
        if ok.any():
            dist = np.abs(sample @ n[ok].T + d[ok])
            counts[ok] = np.count_nonzero(dist < threshold, axis=0)
        running = np.maximum.accumulate(np.maximum(counts, best_count))
        req = _required_iterations(running / m, confidence)
        stop = np.flatnonzero(drawn + np.arange(1, b + 1) >= req)
        used = b if stop.size == 0 or running[stop[0]] == 0 else int(stop[0]) + 1
        for j in np.flatnonzero(ok[:used]):
            top.append((int(counts[j]), n[j], float(d[j])))
        accepted += int(np.count_nonzero(ok[:used]))
        top.sort(key=lambda item: -item[0])
        del top[rescore:]
        best_count = int(running[used - 1])
        needed = float(req[used - 1]) if best_count > 0 else float(max_iterations)
        drawn += used
        if used < b:
            break
    return top, drawn, accepted


def _best_refitted(cloud: PointCloud, valid_idx, top, up, cos_tilt, threshold, rng,
                   rescore_points, refine_points):
    """The best of ``top`` re-scored on evenly spread valid points, refitted by least squares
    on its main inlier regions: (normal, offset, the main regions' pixels or None)."""
    best = None
    # the subgrid of every second pixel serves the refit, and the re-scoring when it is as dense
    half = _half_grid(cloud)
    # the best few are re-scored on a larger subset (evenly spread points), then the winner on all
    check = _spread(cloud, valid_idx, rescore_points, half)
    for _, n, d in top:
        count = int(np.count_nonzero(np.abs(_distances(check, n, d)) < threshold))
        if best is None or count > best[0]:
            best = (count, n, d)
    _, n, d = best
    points, allowed = _support(cloud, n, d, threshold, half)
    n, d = _refine(points, up, rng, refine_points)
    if n @ up < cos_tilt:
        # the least-squares fit left the prior: keep the hypothesis that satisfied it
        n, d = best[1], best[2]
    return n, d, allowed


def _half_grid(cloud: PointCloud) -> list[np.ndarray] | None:
    """The x, y and z planes (h, w) of every second row and column of an organized cloud (not
    of a tiny one), each contiguous: the thin passes over them run at full speed."""
    if not cloud.organized or min(cloud.shape) < 16:
        return None
    return [np.ascontiguousarray(cloud.points[::2, ::2, c]) for c in range(3)]


def _spread(cloud: PointCloud, valid_idx: np.ndarray, count: int,
            half: list[np.ndarray] | None = None) -> np.ndarray | list[np.ndarray]:
    """About ``count`` points (M, 3) evenly spread over the cloud: a regular subgrid of an
    organized cloud (invalid points, NaN, count as no inlier), every k-th valid point else.
    ``half`` is the organized cloud's subgrid of every second pixel (:func:`_half_grid`), if at
    hand: it is returned when it is that subgrid."""
    if cloud.organized:
        k = max(1, int(math.sqrt(cloud.size / max(count, 1))))
        if k == 2 and half is not None:
            return half
        return np.ascontiguousarray(cloud.points[::k, ::k]).reshape(-1, 3)
    return cloud.flat[valid_idx[:: max(1, valid_idx.size // count)]]


def _support(cloud: PointCloud, n: np.ndarray, d: float, threshold: float,
             half: list[np.ndarray] | None) -> tuple[_Gather, np.ndarray | None]:
    """The inliers in the plane's main image regions (:func:`main_regions`) to refit it on
    (:class:`_Gather` of them), and the pixels (image shape) of those regions (None: all of
    them).

    On an organized cloud the inliers are found on every second row and column
    only (``half``; its 4x coarser cells for the regions are 8x coarser on the full grid).
    """
    if half is None:
        near = np.abs(_distances(cloud.flat, n, d)) < threshold
        allowed = region_mask(near, cloud.shape)
        fit = near if allowed is None else near & allowed.reshape(-1)
        return _Gather([cloud.flat[:, c] for c in range(3)], np.flatnonzero(fit)), allowed
    H, W = cloud.shape
    near = np.abs(_distances(half, n, d)) < threshold
    allowed = region_mask(near.reshape(-1), near.shape)
    fit = np.flatnonzero(near if allowed is None else near & allowed)
    if allowed is not None:
        allowed = np.repeat(np.repeat(allowed, 2, axis=0), 2, axis=1)[:H, :W]
    return _Gather([c.reshape(-1) for c in half], fit), allowed


@dataclass(frozen=True)
class _Gather:
    """Points given as coordinate columns (x, y, z, each (N,)) and the indices of the ones
    meant among them."""

    columns: list[np.ndarray]
    idx: np.ndarray

    def take(self, idx: np.ndarray) -> np.ndarray:
        """The meant points at positions ``idx`` of :attr:`idx`, (M, 3) float64."""
        sel = self.idx[idx]
        return np.stack([c[sel] for c in self.columns], axis=1).astype(np.float64)


def thesis_ransac(
    cloud: PointCloud,
    *,
    iterations: int = 1000,
    threshold: float = 0.02,
    min_model_inliers: int = 800,
    min_inlier_fraction: float = 0.6,
    up: np.ndarray | None = None,
    rng: np.random.Generator | int | None = 0,
) -> Plane:
    """The thesis' Algorithm 1, faithfully: the baseline.

    Invalid points are dropped; ``iterations`` random 3-point models are each
    scored on all points (distance below ``threshold``); among the models with
    more than ``min_model_inliers`` inliers and at least ``min_inlier_fraction``
    of the points, the one with the lowest accumulated inlier distance wins.
    No prior on the plane's orientation. Raises NoTableFound if no model qualifies.
    """
    t0 = time.perf_counter()
    cloud = _check_cloud(cloud)
    threshold = _check_threshold(threshold)
    if int(iterations) < 1:
        raise InvalidInput(f"iterations must be >= 1, got {iterations!r}")
    if not (0.0 <= min_inlier_fraction <= 1.0):
        raise InvalidInput(f"min_inlier_fraction must be in [0, 1], got {min_inlier_fraction!r}")
    up, _ = resolve_up(cloud, up, None)
    rng = np.random.default_rng(rng)
    valid_idx = cloud.valid_indices
    if valid_idx.size < 3:
        raise NoTableFound(
            f"no table: the cloud has only {valid_idx.size} valid points (need at least 3)")
    pts = cloud.flat[valid_idx]
    needed = max(min_model_inliers + 1, math.ceil(min_inlier_fraction * pts.shape[0]))
    best: tuple[float, np.ndarray, float] | None = None
    for _ in range(int(iterations)):
        p1, p2, p3 = pts[rng.integers(0, pts.shape[0], 3)].astype(np.float64)
        n = np.cross(p1 - p2, p1 - p3)
        norm = np.linalg.norm(n)
        if norm < 1e-12:
            continue
        d = -n @ p1
        dist = np.abs(pts @ (n / norm).astype(np.float32) + np.float32(d / norm))
        inl = dist < threshold
        count = int(np.count_nonzero(inl))
        if count < needed:
            continue
        err = float(dist[inl].sum())
        if best is None or err < best[0]:
            best = (err, n / norm, d / norm)
    if best is None:
        raise NoTableFound(
            f"no table: no model of {iterations} reached {needed} inliers "
            f"({min_inlier_fraction:.0%} of {pts.shape[0]} valid points, threshold {threshold} m)"
        )
    _, n, d = best
    if n @ up < 0:
        n, d = -n, -d
    inliers = np.abs(_distances(cloud.flat, n, d)) < threshold
    return Plane(
        normal=n,
        offset=float(d),
        inliers=inliers.reshape(cloud.shape),
        inlier_count=int(np.count_nonzero(inliers)),
        iterations=int(iterations),
        time_s=time.perf_counter() - t0,
        method="thesis",
        threshold=threshold,
        frame=cloud.frame,
        settings={"min_model_inliers": min_model_inliers,
                  "min_inlier_fraction": min_inlier_fraction},
    )


def find_table(cloud: PointCloud, *, method: str = "ransac", **kwargs: Any) -> Plane:
    """Find the table plane: ``method="ransac"`` (table prior, adaptive) or ``"thesis"``.

    Keyword arguments go to :func:`ransac_table` or :func:`thesis_ransac`.
    Raises NoTableFound, with the reason, when no plane qualifies.
    """
    if method == "ransac":
        return ransac_table(cloud, **kwargs)[0]
    if method == "thesis":
        return thesis_ransac(cloud, **kwargs)
    raise InvalidInput(f"unknown plane method {method!r} (use 'ransac' or 'thesis')")
