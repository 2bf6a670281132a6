"""What the robot's own camera says of an object it picked: is the spot where it stood still
occupied, and did something arrive in the bin.

Both looks grid a rectangle (an object's footprint, a bin's floor) into cells and keep the
lowest point the cloud shows in each: a head camera looking down sees the first surface along
each ray, so a cell whose lowest point lies on the surface the object stood on shows that
surface free, one whose lowest point lies within the object's height shows something standing
there, and a cell with no point or only higher ones (the arm, or the object in the hand, in
the way) shows nothing either way. Clouds in the base frame; metres.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

#: edge (m) of a grid cell
CELL = 0.01
#: the rectangle's border (m) left out: the side faces of a box lie on it, and the perceived
#: box's edges are uncertain by about this much
INSET = 0.01
#: a lowest point at most this high (m) above the surface shows the surface itself (the
#: Kinect's depth noise at a metre is a few mm)
SURFACE = 0.006
#: a box's top face is seen up to this high (m) above its height
TOP_SLACK = 0.015
#: least fraction of the cells a verdict needs, and how many times the other count
QUORUM, MAJORITY = 0.4, 2
#: a bin cell whose lowest point rose this much (m) between two looks got something new
RAISED = 0.01
#: what stands higher than this (m) above a bin's rim is not in it
ABOVE_RIM = 0.04
#: least fraction of an object's middle face whose cells must rise to show it arrived (in
#: the MuJoCo trial objects that arrived raised 27 to 132 cells, a fall onto the bin's
#: rim 8)
ARRIVAL = 0.3


class Seen(StrEnum):
    """A look's verdict."""

    OCCUPIED = "occupied"  # something stands there (in the bin: something new arrived)
    VACANT = "vacant"      # the surface is seen free (in the bin: nothing new)
    UNKNOWN = "unknown"    # too little seen to tell (hidden by the arm, out of view)


@dataclass(frozen=True)
class Look:
    """A look's verdict and its counts of cells: occupied (or, in the bin, raised), vacant
    (or unchanged), of ``cells``."""

    seen: Seen
    occupied: int
    vacant: int
    cells: int

    def describe(self) -> str:
        return f"{self.occupied} of {self.cells} cells occupied, {self.vacant} free"


def lowest_in_cells(points: np.ndarray, frame: np.ndarray, size, height: np.ndarray,
                    floor: float = -0.02, ceiling: float = np.inf) -> np.ndarray:
    """The lowest ``height`` (m, one per point) of the ``points`` (N, 3; NaN rows skipped)
    in each :data:`CELL` cell of the ``size`` (x, y; m) rectangle centred at ``frame``'s
    origin along its x and y axes (4x4, base frame), :data:`INSET` in from its border (at
    most a quarter of its size); points lower than ``floor`` or higher than ``ceiling`` are
    ignored. Shape (ny, nx); NaN where no point falls."""
    size = np.asarray(size, float)[:2]
    half = np.maximum(0.5 * size - INSET, 0.25 * size)  # a small rectangle keeps its middle
    n = np.maximum(np.floor(2 * half / CELL).astype(int), 1)
    local = (np.asarray(points, float) - frame[:3, 3]) @ frame[:3, :2]
    inside = np.all(np.abs(local) < half, axis=1) & (height >= floor) & (height <= ceiling)
    inside &= np.isfinite(height)
    ij = np.minimum(((local[inside] + half) / (2 * half) * n).astype(int), n - 1)
    out = np.full(n[1] * n[0], np.inf)
    np.minimum.at(out, ij[:, 1] * n[0] + ij[:, 0], height[inside])
    out[np.isinf(out)] = np.nan
    return out.reshape(n[1], n[0])


def _verdict(occupied: int, vacant: int, cells: int) -> Look:
    for seen, a, b in ((Seen.OCCUPIED, occupied, vacant), (Seen.VACANT, vacant, occupied)):
        if a >= QUORUM * cells and a >= MAJORITY * b:
            return Look(seen, occupied, vacant, cells)
    return Look(Seen.UNKNOWN, occupied, vacant, cells)


def footprint_look(cloud, plane, obj) -> Look:
    """Whether ``cloud`` (base frame) still shows the perceived object ``obj`` (its box
    ``frame``, ``extents``, ``bottom`` and ``height`` above the table ``plane``) where it
    stood: OCCUPIED when enough cells show a point between just above its bottom and its
    top (:data:`TOP_SLACK` over), VACANT when enough show the surface it stood on, else
    UNKNOWN."""
    pts = cloud.flat
    h = plane.signed_distance(pts).astype(float)
    bottom = float(obj.bottom)
    low = lowest_in_cells(pts, np.asarray(obj.frame, float), obj.extents, h - bottom)
    top = float(obj.height) + TOP_SLACK
    occupied = int(np.sum((low > SURFACE) & (low <= top)))
    vacant = int(np.sum(low <= SURFACE))
    return _verdict(occupied, vacant, low.size)


def bin_look(before, after, region, extents, spot=None) -> Look:
    """Whether something of ``extents`` (m) arrived in the bin ``region`` between the clouds
    ``before`` and ``after`` (base frame): OCCUPIED when the lowest point rose by
    :data:`RAISED` in cells covering at least :data:`ARRIVAL` of the object's middle face
    (its shortest by its longest extent: fallen on its side or on end, it covers at least
    about that much),
    VACANT when the bin's floor is seen in both looks (:data:`QUORUM` of its cells) and no
    cell rose, else UNKNOWN. With ``spot`` (x, y, z; m) only the cells within the object's
    longest extent of it count (what the release may have moved elsewhere in the bin does
    not). Points more than :data:`ABOVE_RIM` above the rim (the arm passing over it, the
    table beside it) are left out."""
    frame = np.asarray(region.frame, float)
    floor, ceiling = float(region.centre[2]), float(region.wall_height) + ABOVE_RIM
    lows = [lowest_in_cells(c.flat, frame, region.size, c.flat[:, 2].astype(float) - floor,
                            ceiling=ceiling) for c in (before, after)]
    both = np.isfinite(lows[0]) & np.isfinite(lows[1])
    cells = lows[1].size
    if spot is not None:
        near = _near(frame, region.size, lows[0].shape, spot, float(np.max(extents)))
        both &= near
        cells = int(near.sum())
    diff = np.where(both, lows[1] - np.where(both, lows[0], 0.0), 0.0)
    raised = int(np.sum(both & (diff >= RAISED)))
    e = np.sort(np.asarray(extents, float))
    face = max(int(e[0] * e[2] / CELL**2 * ARRIVAL), 2)
    if raised >= face:
        return Look(Seen.OCCUPIED, raised, int(both.sum()) - raised, cells)
    if raised == 0 and both.sum() >= QUORUM * cells:
        return Look(Seen.VACANT, 0, int(both.sum()), cells)
    return Look(Seen.UNKNOWN, raised, int(both.sum()) - raised, cells)


def _near(frame, size, shape, spot, radius: float) -> np.ndarray:
    """Which cells of :func:`lowest_in_cells`' grid (``shape``) over the ``size`` rectangle
    at ``frame`` have their centre within ``radius`` (m) of ``spot`` (x, y)."""
    size = np.asarray(size, float)[:2]
    half = np.maximum(0.5 * size - INSET, 0.25 * size)
    ny, nx = shape
    u = (np.arange(nx) + 0.5) / nx * 2 * half[0] - half[0]
    v = (np.arange(ny) + 0.5) / ny * 2 * half[1] - half[1]
    uu, vv = np.meshgrid(u, v)
    local = (np.asarray(spot, float)[:2] - frame[:2, 3]) @ frame[:2, :2]
    return np.hypot(uu - local[0], vv - local[1]) <= radius
