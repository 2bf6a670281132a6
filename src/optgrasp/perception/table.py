"""The robot's table prior: which horizontal plane of a base-frame cloud is the table.

A room seen from the head shows several horizontal planes: the floor, chair
seats, shelves, the tops of large boxes, the table. The table is the one the
arm can work on: its height lies in the band of table heights from which the
tool reaches a grasp point (``min_grasp_height`` to ``max_grasp_height``
above the top, in a grasping orientation, in front of the robot), derived
from the robot model by sampling its joint space; it is one connected surface
large enough to be a table (visible area and shorter side of its largest
connected region in the image: the tops of separate boxes at one height do
not add up to a table); it is not the top of something standing on another
candidate; part of it is within the arm's horizontal reach; and it shows
objects on it or the extent of a bare table, unless no candidate does (a
plane cut by the image border may pass without either). Among several, the
nearest to the arm (or the highest, or the largest, on request).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from optgrasp.errors import InvalidInput
from optgrasp.perception.cloud import PointCloud
from optgrasp.perception.grid import grid_normals
from optgrasp.perception.orientation import min_area_rectangle, plane_basis
from optgrasp.perception.support import hull_equations, inside_share

CHOICES = ("nearest", "highest", "largest")


@dataclass(frozen=True)
class TablePrior:
    """Where a table can be for this robot (base frame, metres).

    ``band`` = (low, high) table heights; ``origin`` (x, y) of the arm's
    first joint and ``reach`` its horizontal reach (the visible part of a
    table must start within ``reach + reach_margin``: its nearest edge may be
    out of view below the image, and any distance goes when the image border
    cuts the plane); a table must show at
    least ``min_area`` m^2 with a shorter side of ``min_side`` and objects on
    it (``min_object_points`` points over it, on every 16th pixel), or
    ``bare_area`` m^2 without (a chair seat is smaller), unless the image
    border cuts it (its extent is then only a lower bound); ``choice``
    among several: "nearest" (to ``origin``), "highest" or "largest".
    """

    band: tuple[float, float]
    origin: tuple[float, float]
    reach: float
    min_area: float = 0.06
    min_side: float = 0.2
    choice: str = "nearest"
    source: str = ""
    reach_margin: float = 0.15
    bare_area: float = 0.3
    min_object_points: int = 20

    def __post_init__(self) -> None:
        lo, hi = (float(v) for v in self.band)
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            raise InvalidInput("table band must be (low, high) heights with low < high, "
                               f"got {self.band!r}")
        if self.choice not in CHOICES:
            raise InvalidInput(f"table choice must be one of {CHOICES}, got {self.choice!r}")
        if not (np.isfinite(self.reach) and self.reach > 0):
            raise InvalidInput(f"reach must be a positive length in metres, got {self.reach!r}")
        object.__setattr__(self, "band", (lo, hi))

    def with_choice(self, choice: str) -> TablePrior:
        """The same prior choosing by ``choice`` among plausible tables."""
        return TablePrior(self.band, self.origin, self.reach, self.min_area, self.min_side, choice,
                          self.source, self.reach_margin, self.bare_area, self.min_object_points)


def robot_table_prior(robot=None, *, samples: int = 20000, cone_deg: float = 30.0,
                      min_grasp_height: float = 0.02, max_grasp_height: float = 0.10,
                      choice: str = "nearest", seed: int = 0) -> TablePrior:
    """The table prior of ``robot`` (default: Justina's right arm), from ``samples`` random
    configurations within its joint limits.

    Tool positions in front of the arm (x > 0) with the approach axis within
    ``cone_deg`` of straight down or of horizontal are the grasping ones; the
    band is (1st percentile of their heights - ``max_grasp_height``,
    99th percentile - ``min_grasp_height``). The reach is the 99th percentile
    of their horizontal distance from the first joint.
    """
    if robot is None:
        from optgrasp.robot import load_robot  # the default robot, loaded only when asked for

        robot = load_robot()
    if not (0 <= min_grasp_height < max_grasp_height):
        raise InvalidInput("need 0 <= min_grasp_height < max_grasp_height, "
                           f"got {min_grasp_height}, {max_grasp_height}")
    band, origin, reach = _reach_stats(robot, int(samples), float(cone_deg), int(seed))
    return TablePrior((band[0] - max_grasp_height, band[1] - min_grasp_height), origin, reach,
                      choice=choice,
                      source=f"{getattr(robot, 'name', 'robot')} ({samples} samples)")


_REACH: dict[tuple, tuple] = {}


def _reach_stats(robot, samples: int, cone_deg: float, seed: int) -> tuple:
    """Band of grasping tool heights, arm origin (x, y) and horizontal reach; cached per robot."""
    key = (id(robot), samples, cone_deg, seed)
    hit = _REACH.get(key)
    if hit is not None and hit[0] is robot:
        return hit[1]
    rng = np.random.default_rng(seed)
    T = robot.chain.fk(rng.uniform(robot.lower, robot.upper, size=(samples, robot.nq)))
    p, az = T[:, :3, 3], T[:, 2, 2]
    c, s = math.cos(math.radians(cone_deg)), math.sin(math.radians(cone_deg))
    grasp = (p[:, 0] > 0) & ((-az >= c) | (np.abs(az) <= s))
    if np.count_nonzero(grasp) < 100:
        raise InvalidInput(f"{getattr(robot, 'name', 'robot')}: too few grasping poses in front "
                           f"of the arm ({np.count_nonzero(grasp)} of {samples}) to derive a "
                           "table band")
    z = p[grasp, 2]
    o = robot.chain.placements[0][:3, 3]
    r = np.hypot(p[grasp, 0] - o[0], p[grasp, 1] - o[1])
    stats = ((float(np.percentile(z, 1)), float(np.percentile(z, 99))), (float(o[0]), float(o[1])),
             float(np.percentile(r, 99)))
    _REACH[key] = (robot, stats)
    return stats


@dataclass(frozen=True)
class PlaneCandidate:
    """A horizontal plane seen in a base-frame cloud: height (m), visible ``area`` (m^2),
    sides of its bounding rectangle and centre (x, y), all of its largest connected region
    (``xy``: its main regions, subsampled), the horizontal ``distance`` of its
    nearest point from the arm, points of ``objects`` over it, whether the image border
    cuts it (``truncated``), and why it is not the table ("" if it can be)."""

    height: float
    area: float
    length: float
    width: float
    centre: tuple[float, float]
    distance: float
    pixels: int
    objects: int = 0
    truncated: bool = False
    reason: str = ""
    xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)), repr=False)

    def describe(self) -> str:
        return (f"z = {self.height:.2f} m ({self.length:.2f} x {self.width:.2f} m, "
                f"{self.distance:.2f} m from the arm)")


def horizontal_planes(cloud: PointCloud, prior: TablePrior, *, step: int = 4,
                      max_tilt_deg: float = 10.0, bin_size: float = 0.01, tolerance: float = 0.02,
                      min_points: int = 200) -> list[PlaneCandidate]:
    """Horizontal planes of a base-frame cloud, largest first.

    Up-facing pixels (grid normals within ``max_tilt_deg`` of +z, every
    ``step``-th pixel; all points of an unorganized cloud) vote in a height
    histogram of ``bin_size`` bins; each peak of at least ``min_points`` votes
    is a plane, sized by its largest connected region in the image.
    """
    rest = cloud.flat[cloud.valid_indices[:: step * step]]
    if cloud.organized:
        p = cloud.points[::step, ::step]
        valid = ~np.isnan(p[..., 0])
        n = grid_normals(p, valid, 3, 1)
        with np.errstate(invalid="ignore"):
            # a missing pixel amid a plane has a normal (from its neighbours), not a point
            up = valid & (n[..., 2] >= math.cos(math.radians(max_tilt_deg)))
        pts, grid = p[up], up
    else:
        pts, grid = cloud.flat[cloud.valid_indices], None
        p = None
    if pts.shape[0] < min_points:
        return []
    z = pts[:, 2].astype(float)
    lo = math.floor(z.min() / bin_size)
    hist = np.bincount(np.floor(z / bin_size).astype(np.int64) - lo)
    smooth = np.convolve(hist, [1, 1, 1], mode="same")
    peaks = np.flatnonzero((smooth >= min_points) & (smooth == ndimage.maximum_filter1d(smooth, 5)))
    out: list[PlaneCandidate] = []
    for k in peaks:
        centre_z = (k + lo + 0.5) * bin_size
        near = np.abs(z - centre_z) < tolerance
        height = float(np.median(z[near]))
        if any(abs(height - c.height) < tolerance for c in out):
            continue
        truncated = False
        if grid is not None:
            mask = np.zeros(grid.shape, dtype=bool)
            mask[grid] = near
            xy, surface, region = _main_region(mask, p)
            truncated = bool(region[:2].any() or region[-2:].any() or region[:, :2].any()
                             or region[:, -2:].any())
        else:
            xy = surface = pts[near, :2].astype(float)
        if surface.shape[0] < 3:
            continue
        out.append(_candidate(height, xy, surface, prior, _objects_over(height, xy, rest),
                              truncated))
    out.sort(key=lambda c: -c.area)
    return out


def _main_region(mask: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, y) of the pixels of ``mask``'s largest 8-connected region and those at least a quarter
    its size, (x, y) of the largest region alone (the one connected surface), and the mask of
    the kept pixels."""
    lab, n = ndimage.label(ndimage.binary_closing(mask, np.ones((3, 3), bool)) & mask,
                           np.ones((3, 3), int))
    if n == 0:
        empty = np.zeros((0, 2))
        return empty, empty, np.zeros(mask.shape, dtype=bool)
    sizes = np.bincount(lab.ravel())
    sizes[0] = 0
    keep = sizes >= 0.25 * sizes.max()
    region = keep[lab] & mask
    largest = (lab == int(np.argmax(sizes))) & mask
    return p[region][:, :2].astype(float), p[largest][:, :2].astype(float), region


def _objects_over(height: float, xy: np.ndarray, points: np.ndarray, low: float = 0.02,
                  high: float = 0.4) -> int:
    """Number of ``points`` between ``low`` and ``high`` above the plane over its footprint."""
    h = points[:, 2] - height
    above = points[(h > low) & (h < high)]
    if above.shape[0] == 0:
        return 0
    eq = hull_equations(xy)
    if eq is None:
        return 0
    inside = np.all(above[:, :2] @ eq[:, :2].T + eq[:, 2] <= 0.0, axis=1)
    return int(np.count_nonzero(inside))


def _candidate(height: float, xy: np.ndarray, surface: np.ndarray, prior: TablePrior,
               objects: int, truncated: bool) -> PlaneCandidate:
    """The candidate at ``height`` whose main regions are ``xy`` (N, 2); its size is that of
    ``surface`` (M, 2), the largest connected region: the tops of separate boxes at one height
    are separate small surfaces, not one table."""
    rect = min_area_rectangle(surface[:: max(1, surface.shape[0] // 4000)], trim=0.01)
    d = np.hypot(xy[:, 0] - prior.origin[0], xy[:, 1] - prior.origin[1])
    return PlaneCandidate(height, rect.hull_area, rect.length, rect.width,
                          (float(rect.centre[0]), float(rect.centre[1])), float(d.min()),
                          xy.shape[0], objects, truncated, xy=xy[:: max(1, xy.shape[0] // 2000)])


def judge(candidates: list[PlaneCandidate], prior: TablePrior) -> list[PlaneCandidate]:
    """The candidates with ``reason`` set for those that cannot be the table."""
    lo, hi = prior.band
    out = []
    for c in candidates:
        reason = ""
        if c.height < lo:
            reason = f"below the reachable band {lo:.2f}-{hi:.2f} m"
        elif c.height > hi:
            reason = f"above the reachable band {lo:.2f}-{hi:.2f} m"
        elif c.area < prior.min_area or c.width < prior.min_side or (
                c.objects < prior.min_object_points and c.area < prior.bare_area
                and not c.truncated):
            reason = (f"too small for a table ({c.area:.2f} m^2, {c.width:.2f} m across, "
                      f"{'objects on it' if c.objects >= prior.min_object_points else 'bare'}; "
                      f"need {prior.min_area:.2f} m^2 and {prior.min_side:.2f} m with objects "
                      "on it, "
                      f"{prior.bare_area:.2f} m^2 bare)")
        elif c.distance > prior.reach + prior.reach_margin and not c.truncated:
            reason = f"out of reach ({c.distance:.2f} m away, reach {prior.reach:.2f} m)"
        elif c.centre[0] - prior.origin[0] <= 0:
            reason = "not in front of the robot"
        out.append(c if not reason else _with_reason(c, reason))
    # the top of something standing on a lower plausible plane is not the table
    for i, c in enumerate(out):
        if c.reason:
            continue
        for o in out:
            if o is not c and not o.reason and o.height < c.height - 0.03 and \
                    inside_share(c.xy, hull_equations(o.xy), 0.02) >= 0.8:
                out[i] = _with_reason(c, f"stands on the plane at z = {o.height:.2f} m")
                break
    return _prefer_evidence(out, prior)


def _has_evidence(c: PlaneCandidate, prior: TablePrior) -> bool:
    """Whether ``c`` shows itself a table: objects on it or the extent of a bare table
    (a plane passes without either only because the image border cuts it)."""
    return c.objects >= prior.min_object_points or c.area >= prior.bare_area


def _prefer_evidence(out: list[PlaneCandidate], prior: TablePrior) -> list[PlaneCandidate]:
    """``out`` with the plausible candidates that lack the evidence of a table set aside when
    another plausible one has it (the top of a box at the image border is bare and small)."""
    proof = [c for c in out if not c.reason and _has_evidence(c, prior)]
    if not proof:
        return out
    best = min(proof, key=lambda c: c.distance)
    return [c if c.reason or _has_evidence(c, prior) else _with_reason(
        c, f"bare and {c.area:.2f} m^2 in view (cut by the image border) while the plane at "
           f"z = {best.height:.2f} m has the evidence of a table") for c in out]


def _with_reason(c: PlaneCandidate, reason: str) -> PlaneCandidate:
    return PlaneCandidate(c.height, c.area, c.length, c.width, c.centre, c.distance, c.pixels,
                          c.objects, c.truncated, reason, c.xy)


def choose_table(candidates: list[PlaneCandidate], prior: TablePrior) -> PlaneCandidate | None:
    """The table among judged candidates by ``prior.choice``, or None."""
    ok = [c for c in candidates if not c.reason]
    if not ok:
        return None
    if prior.choice == "highest":
        return max(ok, key=lambda c: c.height)
    if prior.choice == "largest":
        return max(ok, key=lambda c: c.area)
    return min(ok, key=lambda c: c.distance)


def no_table_message(candidates: list[PlaneCandidate], prior: TablePrior) -> str:
    """Why no table was found: the band searched and the planes seen."""
    lo, hi = prior.band
    if not candidates:
        return ("no table: no horizontal plane in view "
                f"(searched the reachable band {lo:.2f}-{hi:.2f} m)")
    first = candidates[0]
    seen = "; ".join(f"{c.describe()}: {c.reason}" for c in candidates)
    return (f"no table: largest horizontal plane at z = {first.height:.2f} m is {first.reason} "
            f"(planes seen: {seen})")


#: thickness (m) of the slab below the perceived table top that the motion checks treat as
#: the table when it is modelled as a box (ASSUMED: table tops are 2-4 cm thick)
TABLE_THICKNESS = 0.04


def table_box(plane, cloud, thickness: float = TABLE_THICKNESS) -> tuple[NDArray[np.float64],
                                                              NDArray[np.float64]]:
    """The table top as a box (4x4 frame at its centre, full extents in m) from the
    plane's inliers in ``cloud``: their minimum-area rectangle in the plane, ``thickness``
    below it (the cloud's frame)."""

    pts = cloud.flat[plane.inliers.reshape(-1)]
    n = np.asarray(plane.normal, float)
    e1, e2 = plane_basis(n)
    rect = min_area_rectangle(np.stack([pts @ e1, pts @ e2], axis=1))
    c, s = np.cos(rect.angle), np.sin(rect.angle)
    x = c * e1 + s * e2
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(n, x), n])
    on_plane = rect.centre[0] * e1 + rect.centre[1] * e2 - plane.offset * n
    T[:3, 3] = on_plane - 0.5 * thickness * n
    return T, np.array([rect.length, rect.width, thickness])


def over_table(plane, cloud, points) -> NDArray[np.bool_]:
    """Which ``points`` (K, 3; ``cloud``'s frame) project into the table top's rectangle
    (:func:`table_box` of the plane's inliers in ``cloud``); all of them when the plane
    carries no inliers."""
    points = np.asarray(points, float).reshape(-1, 3)
    if getattr(plane, "inliers", None) is None or not np.size(plane.inliers) or not len(points):
        return np.ones(len(points), bool)
    T, extents = table_box(plane, cloud)
    local = (points - T[:3, 3]) @ T[:3, :3]
    return np.all(np.abs(local[:, :2]) <= 0.5 * extents[:2], axis=1)
