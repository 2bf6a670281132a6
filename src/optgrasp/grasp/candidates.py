"""Grasp candidate families: top-down and side grasps with their freedoms and symmetries.

A grasp is parametrised in the object frame (z = table normal, x = long side)
by ``theta = (psi, alpha, s, h)``:

    R = Rz(psi) R_family Ry(alpha) [F],   p = Rz(psi) (s, 0, 0) + (0, 0, h)

``psi`` (rad) turns the hand about the table normal (for a top grasp, about
the approach axis), ``alpha`` (rad) tilts the approach about the closing
axis (tool y) inside a cone, ``s`` (m) slides the grasp point along the
object's axis ``Rz(psi) x`` (top: along the long side; side: along the
approach) and ``h`` (m) is its height above the object's centre. The tool
frame of ``R_family`` is, in object axes: top = (-x, y, -z) (approach down,
closing across y), side = (-z, y, x) (approach along x, closing across y).

Discrete symmetries give one :class:`Variant` each: a box's pi flips
(``psi0`` = 0, pi; and +-pi/2, closing across the long side, when it fits),
a cylinder's free yaw split into sectors, and for side grasps the hand
turned by pi about its approach (``F``, palm up; for a top grasp that is
psi + pi). ``F`` leaves the approach and the hand's extent unchanged, so the
bounds hold for both. Every constraint of a variant
(closing width, fingertips and palm above the table, palm clear of the object,
fingers overlapping it) is turned into bounds on ``theta``, conservatively
over the tilt range, so the optimiser only needs box bounds. Tilting a side
grasp brings the palm to the object's top edge sooner, so the tilt range is
narrowed until the grasp can go (nearly) as deep as a level one: a long box
held by its very end turns in the fingers under its own weight.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from optgrasp.errors import InvalidInput
from optgrasp.grasp.gripper import Gripper
from optgrasp.grasp.target import GraspTarget

FAMILIES = ("top", "side")

R_FAMILY = {
    "top": np.array([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]).T,
    "side": np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]).T,
}

#: Samples of the tilt range over which the bounds are made conservative.
_TILT_SAMPLES = 9
#: Fractions of the tilt range tried, widest first, and how much shallower (m) than the
#: deepest of them a grasp may be held to keep a wider range.
_TILT_FRACTIONS = (1.0, 0.5, 0.25, 0.0)
_DEPTH_SLACK = 0.01
#: Share of the room an object leaves between the open fingertips that turning the hand
#: about the table normal (the yaw tolerance) may take: the fingers' clearance floor holds
#: over the whole yaw range, and a wider range costs depth (a quarter loses the paper
#: bag's side grasp: held too far from its centre).
_TURN_SHARE = 0.1


#: The hand turned by pi about its approach axis (a parallel gripper's own symmetry).
FLIP = np.diag([-1.0, -1.0, 1.0])


@dataclass(frozen=True, eq=False)
class Variant:
    """One family at one discrete symmetry: bounds and nominal value of ``theta``
    (psi, alpha, s, h) in (rad, rad, m, m); ``closing_width`` (m) across the fingers;
    ``flipped``: the hand turned by pi about the approach (side grasps: palm up);
    ``finger_depth`` (m): how far past the object's near face, along the approach, the
    fingertips reach at the deepest grasp the bounds allow; ``clearance_floor`` (m): the
    least free clearance kept on each side of the object (:meth:`Gripper.side_floor`);
    the free clearance per side is ``clearance[0] + clearance[1] * theta[clearance[2]]``
    (m; :func:`clearance_model`)."""

    family: str
    label: str
    psi0: float
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    nominal: NDArray[np.float64]
    closing_width: float
    flipped: bool = False
    finger_depth: float = 0.0
    clearance_floor: float = 0.0
    clearance: tuple[float, float, int] = (math.inf, 0.0, 3)

    def backoff(self, distance: float, clearance: float) -> float:
        """The pre-grasp distance (m) along the approach: ``distance``, or more so that the
        fingertips stay ``clearance`` m short of the object at the pre-grasp."""
        return max(distance, self.finger_depth + clearance)

    @property
    def rotation(self) -> NDArray[np.float64]:
        """``R_family`` (object frame)."""
        return R_FAMILY[self.family]

    @property
    def post(self) -> NDArray[np.float64]:
        """The rotation applied last, in the tool frame: ``FLIP`` or the identity."""
        return FLIP if self.flipped else np.eye(3)


@dataclass(frozen=True)
class Rejection:
    """A variant that cannot hold the object, and why."""

    family: str
    label: str
    reason: str


def rot_z(a: float) -> NDArray[np.float64]:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_y(a: float) -> NDArray[np.float64]:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def local_pose(family: str, theta, flipped: bool = False) -> NDArray[np.float64]:
    """Tool pose (4x4) in the object frame for ``theta`` = (psi, alpha, s, h) of ``family``;
    ``flipped`` turns the hand by pi about its approach axis."""
    psi, alpha, s, h = (float(v) for v in theta)
    Rz = rot_z(psi)
    T = np.eye(4)
    R = Rz @ R_FAMILY[family] @ rot_y(alpha)
    T[:3, :3] = R @ FLIP if flipped else R
    T[0, 3], T[1, 3], T[2, 3] = Rz[0, 0] * s, Rz[1, 0] * s, Rz[2, 0] * s + h
    return T


def grasp_pose(target: GraspTarget, family: str, theta, flipped: bool = False
               ) -> NDArray[np.float64]:
    """Tool pose (4x4, base frame) of the grasp ``theta`` of ``family`` on ``target``."""
    return target.frame @ local_pose(family, theta, flipped)


def grasp_poses(target: GraspTarget, family: str, thetas, flipped: bool = False
                ) -> NDArray[np.float64]:
    """:func:`grasp_pose` of every row of ``thetas`` (K, 4): poses (K, 4, 4), base frame."""
    th = np.asarray(thetas, float).reshape(-1, 4)
    c, s = np.cos(th[:, 0]), np.sin(th[:, 0])
    Rz = np.zeros((th.shape[0], 3, 3))
    Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = c, -s, s, c, 1.0
    R = Rz @ R_FAMILY[family] @ _rot_y_stack(th[:, 1])
    if flipped:
        R = R @ FLIP
    T = np.zeros((th.shape[0], 4, 4))
    T[:, :3, :3] = R
    T[:, :3, 3] = Rz[:, :, 0] * th[:, 2:3]
    T[:, 2, 3] += th[:, 3]
    T[:, 3, 3] = 1.0
    return target.frame @ T


def _rot_y_stack(alphas: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`rot_y` of every angle (rad): (A, 3, 3)."""
    c, s = np.cos(alphas), np.sin(alphas)
    R = np.zeros((alphas.size, 3, 3))
    R[:, 0, 0], R[:, 0, 2], R[:, 1, 1], R[:, 2, 0], R[:, 2, 2] = c, s, 1.0, -s, c
    return R


def _width(target: GraspTarget, phi: float) -> float:
    """Object extent (m) along the in-plane direction at angle ``phi + pi/2`` (closing)."""
    if target.shape == "cylinder":
        return 2.0 * target.radius
    L, W = target.extents[:2]
    return float(L * abs(math.sin(phi)) + W * abs(math.cos(phi)))


def _symmetries(target: GraspTarget, yaw_tolerance: float, sectors: int
                ) -> list[tuple[str, float, float]]:
    """(label, psi0, half range of psi) of each discrete symmetry."""
    if target.shape == "cylinder":
        half = math.pi / sectors
        return [(f"yaw{k * 360 // sectors}", 2 * math.pi * k / sectors - (2 * math.pi if
                 2 * k > sectors else 0.0), half) for k in range(sectors)]
    return [("0", 0.0, yaw_tolerance), ("pi", math.pi, yaw_tolerance),
            ("+pi/2", math.pi / 2, yaw_tolerance), ("-pi/2", -math.pi / 2, yaw_tolerance)]


def clearance_model(target: GraspTarget, gripper: Gripper, family: str, psi0: float
                    ) -> tuple[float, float, int]:
    """The free clearance per side (m) at the nominal yaw as a linear function of one grasp
    parameter: ``(c0, slope, k)`` with clearance = c0 + slope * theta[k].

    The object's near face sits ``depth`` behind the grasp point (top: H/2 - h; side:
    s + D/2 for the depth D along the approach; the tilt is left out), where the fingers'
    gap is :meth:`Gripper.side_clearance`'s, linear in the depth.
    """
    width = _width(target, psi0)
    if family == "top":
        k, base, sign = 3, float(target.extents[2]) / 2, -1.0
    else:
        k, base, sign = 2, depth_extent(target, psi0) / 2, 1.0
    per_depth = 0.5 * (gripper.max_opening - gripper.base_opening) / gripper.finger_length
    # the gap's line, not clamped to the fingers: the bounds keep the face between them
    c0 = 0.5 * (gripper.max_opening - width) - per_depth * (base + gripper.tip_offset)
    return c0, -sign * per_depth, k


#: the yaw samples of the fitting tests as fractions of a half range: -1..1 and 1..0
_UNIT9 = np.linspace(-1.0, 1.0, 9)
_DOWN16 = np.linspace(1.0, 0.0, 16)


def _turned_width(target: GraspTarget, psi0: float, dpsi: float) -> float:
    """Widest the object gets across the fingers (m) on psi0 +- dpsi: its width plus twice
    the sideways shift of a grasp point slid by up to half its depth (as
    :func:`_fitting_half_range` counts it)."""
    if target.shape == "cylinder":
        return 2.0 * target.radius
    e = dpsi * _UNIT9
    L, W = target.extents[:2]
    width = L * np.abs(np.sin(psi0 + e)) + W * np.abs(np.cos(psi0 + e))
    return float(np.max(width + depth_extent(target, psi0) * np.abs(np.sin(e))))


def _fitting_half_range(target: GraspTarget, psi0: float, half: float, usable: float) -> float:
    """Largest ``d <= half`` such that on all of psi0 +- d the object fits between the
    fingers: its width across them, plus twice the sideways shift ``|s| sin(e)`` of a grasp
    point slid by up to half the object's depth along the turned axis."""
    if target.shape == "cylinder":
        return half
    depth = depth_extent(target, psi0)
    ds = half * _DOWN16
    e = ds[:, None] * _UNIT9                                          # (16, 9)
    L, W = target.extents[:2]
    width = L * np.abs(np.sin(psi0 + e)) + W * np.abs(np.cos(psi0 + e))
    fits = np.all(width + depth * np.abs(np.sin(e)) <= usable, axis=1)
    return float(ds[np.argmax(fits)]) if fits.any() else 0.0


def _bounds(target: GraspTarget, gripper: Gripper, family: str, psi0: float, dpsi: float,
            tilt: tuple[float, float], margin: float = 0.0, floor: float | None = None,
            turned: float | None = None) -> tuple[NDArray, NDArray] | str:
    """Bounds of theta, or the reason there are none; the palm keeps ``margin`` (m) more
    clearance from the object and the fingers ``floor`` (m, default the gripper's
    ``finger_clearance``) on each side of it. ``turned``: :func:`_turned_width` of
    ``psi0`` and ``dpsi`` when the caller has it."""
    return _bounds_many(target, gripper, family, psi0, dpsi, ((float(tilt[0]), float(tilt[1])),),
                        margin, floor, turned)[0]


def _bounds_many(target: GraspTarget, gripper: Gripper, family: str, psi0: float,
                 dpsi: float, tilts: tuple[tuple[float, float], ...], margin: float = 0.0,
                 floor: float | None = None, turned: float | None = None
                 ) -> list[tuple[NDArray, NDArray] | str]:
    """:func:`_bounds` for each tilt range of ``tilts``, in one pass over their samples."""
    if turned is None:
        turned = _turned_width(target, psi0, dpsi)
    # the fingers narrow toward their pivots: the object's width at the nominal yaw sets
    # how far it may enter them
    reach = _depth_limit(gripper, turned, floor) - margin
    z0, low, cos_a = _tilt_fan(gripper, family, tilts)
    h_table = np.max(gripper.table_clearance - target.centre_height - low, axis=1)
    support = _fan_support(target, z0, (psi0 - dpsi, psi0, psi0 + dpsi))       # (F, A, 3)
    # an approach's component along its yaw's in-plane axis is the same for every yaw
    a_s = z0[..., 0]
    depth_along = depth_extent(target, psi0)
    if family == "top":
        s_max = 0.0 if target.shape == "cylinder" else max(
            0.0, min(depth_along / 2 - gripper.finger_width / 2, gripper.max_lever))
        palm = np.max((support + (np.abs(a_s) * s_max - reach)[..., None])
                      / cos_a[..., None], axis=(1, 2))
        return [_top_bounds(target, gripper, psi0, dpsi, t, float(ht), float(hp), s_max)
                for t, ht, hp in zip(tilts, h_table, palm, strict=True)]
    edge = np.min((reach - support - (z0[..., 2] * h_table[:, None])[..., None])
                  / a_s[..., None], axis=(1, 2))
    return [_side_bounds(target, gripper, psi0, dpsi, t, float(ht), float(e), depth_along)
            for t, ht, e in zip(tilts, h_table, edge, strict=True)]


def _top_bounds(target: GraspTarget, gripper: Gripper, psi0: float, dpsi: float,
                tilt: tuple[float, float], h_table: float, h_palm: float, s_max: float
                ) -> tuple[NDArray, NDArray] | str:
    """A top grasp's bounds from the lowest grasp heights the table and the palm allow."""
    H = float(target.extents[2])
    h_lo, h_hi = max(h_table, h_palm), H / 2 - gripper.min_contact
    if h_lo > h_hi:
        if h_table >= h_palm:
            need = gripper.table_clearance + gripper.tip_offset + gripper.min_contact
            return (f"too flat for a top grasp: {H * 1e3:.1f} mm high, the fingertips need "
                    f"{need * 1e3:.1f} mm to clear the table")
        return "the palm would hit the object in a top grasp"
    return (np.array([psi0 - dpsi, tilt[0], -s_max, h_lo]),
            np.array([psi0 + dpsi, tilt[1], s_max, h_hi]))


def _side_bounds(target: GraspTarget, gripper: Gripper, psi0: float, dpsi: float,
                 tilt: tuple[float, float], h_table: float, s_edge: float, depth_along: float
                 ) -> tuple[NDArray, NDArray] | str:
    """A side grasp's bounds from the lowest height the table allows and the deepest grasp
    point ``s_edge`` (m) the palm allows."""
    H = float(target.extents[2])
    h_lo, h_hi = h_table, H / 2 - gripper.finger_width / 2
    if h_lo > h_hi:
        return f"too low for a side grasp: {H * 1e3:.1f} mm high, the hand would hit the table"
    s_lo = -depth_along / 2 + gripper.min_contact
    s_hi = min(depth_along / 2 - gripper.min_contact, s_edge)
    if s_lo > s_hi:
        return (f"too deep along the approach: {depth_along * 1e3:.0f} mm, the palm would "
                "hit the object")
    if s_hi < -gripper.max_lever:
        return (f"held too far from its centre: the palm stops the fingers "
                f"{-s_hi * 1e3:.0f} mm from it along the approach (max_lever "
                f"{gripper.max_lever * 1e3:.0f} mm)")
    s_lo, s_hi = max(s_lo, -gripper.max_lever), min(s_hi, gripper.max_lever)
    return (np.array([psi0 - dpsi, tilt[0], s_lo, h_lo]),
            np.array([psi0 + dpsi, tilt[1], s_hi, h_hi]))


def _fan_support(target: GraspTarget, z0: NDArray[np.float64], psis) -> NDArray[np.float64]:
    """Largest extent (m) of the object from its centre along each approach ``z0`` (..., 3;
    object frame at yaw 0) turned by each yaw of ``psis``: (..., len(psis))."""
    half = target.extents / 2
    tail = np.abs(z0[..., 2:3]) * half[2]
    if target.shape == "cylinder":
        return np.broadcast_to(target.radius * np.hypot(z0[..., 0:1], z0[..., 1:2]) + tail,
                               z0.shape[:-1] + (len(psis),))
    c, s = np.cos(psis), np.sin(psis)
    x, y = z0[..., 0:1], z0[..., 1:2]
    return np.abs(c * x - s * y) * half[0] + np.abs(s * x + c * y) * half[1] + tail


@functools.lru_cache(maxsize=64)
def _tilted_hand(gripper: Gripper, family: str, lo: float, hi: float) -> tuple[NDArray, ...]:
    """What :func:`_bounds` needs of the tilt range ``lo..hi`` (rad) whatever the object,
    computed once per gripper, family and range (read-only): the sampled tilts (A,), their
    rotations Ry (A, 3, 3), the lowest hand point relative to the grasp point along the
    object's z per tilt (A,) and the tilts' cosines (A,)."""
    alphas = np.linspace(lo, hi, _TILT_SAMPLES)
    Ry = _rot_y_stack(alphas)
    low = np.min(gripper.hand_points() @ (R_FAMILY[family] @ Ry)[:, 2, :].T, axis=0)
    out = (alphas, Ry, low, np.cos(alphas))
    for a in out:
        a.flags.writeable = False
    return out


@functools.lru_cache(maxsize=64)
def _tilt_fan(gripper: Gripper, family: str, tilts: tuple[tuple[float, float], ...]
              ) -> tuple[NDArray, ...]:
    """:func:`_tilted_hand` of every tilt range of ``tilts`` (F of them), stacked
    (read-only): the approach directions of the tilted family rotation (F, A, 3; object
    frame at yaw 0), the lowest hand points (F, A) and the tilts' cosines (F, A)."""
    hands = [_tilted_hand(gripper, family, lo, hi) for lo, hi in tilts]
    out = (np.stack([(R_FAMILY[family] @ h[1])[:, :, 2] for h in hands]),
           np.stack([h[2] for h in hands]), np.stack([h[3] for h in hands]))
    for arr in out:
        arr.flags.writeable = False
    return out


@functools.lru_cache(maxsize=256)
def _depth_limit(gripper: Gripper, width: float, floor: float | None) -> float:
    """:meth:`Gripper.depth_limit` (m), remembered per gripper, width and floor."""
    return gripper.depth_limit(width, floor)


def _tilt_bounds(target: GraspTarget, gripper: Gripper, family: str, psi0: float, dpsi: float,
                 tilt: tuple[float, float], margin: float, floor: float
                 ) -> tuple[NDArray, NDArray] | str:
    """Bounds over the widest fraction of ``tilt`` that has bounds and, for a side grasp,
    lets the grasp point go within :data:`_DEPTH_SLACK` of the deepest any fraction allows
    (or reach the object's centre); without any bounds, the reason for the whole range."""
    tried = _bounds_many(target, gripper, family, psi0, dpsi,
                         tuple((k * tilt[0], k * tilt[1]) for k in _TILT_FRACTIONS), margin,
                         floor)
    if family != "side":                  # a top grasp takes the widest range that has bounds
        return next((b for b in tried if not isinstance(b, str)), tried[0])
    ok = [b for b in tried if not isinstance(b, str)]
    if not ok:
        return tried[0]
    deepest = min(0.0, max(float(b[1][2]) for b in ok))
    return next(b for b in ok if float(b[1][2]) >= deepest - _DEPTH_SLACK)


def _finger_depth(target: GraspTarget, gripper: Gripper, family: str, psi0: float,
                  lower: NDArray, upper: NDArray) -> float:
    """How far (m) the fingertips go past the object's near face along the approach at the
    deepest grasp of the bounds (top: below the top face; side: past the end face), over
    the tilt range."""
    if family == "top":
        inside = float(target.extents[2]) / 2 - float(lower[3])
    else:
        inside = float(upper[2]) + depth_extent(target, psi0) / 2
    tilt = max(abs(float(lower[1])), abs(float(upper[1])))
    return max(0.0, inside + gripper.tip_offset) / math.cos(tilt)


def depth_extent(target: GraspTarget, psi: float) -> float:
    """Object extent (m) along the in-plane direction at angle ``psi``."""
    if target.shape == "cylinder":
        return 2.0 * target.radius
    L, W = target.extents[:2]
    return float(L * abs(math.cos(psi)) + W * abs(math.sin(psi)))


def variants(target: GraspTarget, gripper: Gripper, families=FAMILIES,
             max_tilt: float = math.radians(30.0), yaw_tolerance: float = 0.15,
             cylinder_sectors: int = 6, object_margin: float = 0.0
             ) -> tuple[list[Variant], list[Rejection]]:
    """Every variant of ``families`` on ``target`` that ``gripper`` can hold, and the
    rejected ones with their reasons. Angles in rad. ``object_margin`` (m) allows for an
    uncertain box along the approach: the palm keeps it as extra clearance. Across the
    fingers the object keeps :meth:`Gripper.side_floor` of its ``width_sigma`` free on
    each side; a wider one is rejected with its width, the opening and that floor."""
    families = tuple(families)
    for f in families:
        if f not in FAMILIES:
            raise InvalidInput(f"unknown grasp family {f!r}; choose from {FAMILIES}")
    if not families:
        raise InvalidInput("families must name at least one grasp family")
    if not (math.isfinite(max_tilt) and 0.0 <= max_tilt < math.pi / 2):
        raise InvalidInput(f"max_tilt must be in [0, pi/2) rad, got {max_tilt!r}")
    if not (math.isfinite(yaw_tolerance) and 0.0 <= yaw_tolerance <= math.pi / 4):
        raise InvalidInput(f"yaw_tolerance must be in [0, pi/4] rad, got {yaw_tolerance!r}")
    if int(cylinder_sectors) != cylinder_sectors or cylinder_sectors < 1:
        raise InvalidInput(f"cylinder_sectors must be an integer >= 1, got {cylinder_sectors!r}")
    if not (math.isfinite(object_margin) and object_margin >= 0.0):
        raise InvalidInput(f"object_margin must be a finite length >= 0 m, got {object_margin!r}")
    floor = gripper.side_floor(target.width_sigma)
    usable = gripper.widest(floor)
    out: list[Variant] = []
    rejected: list[Rejection] = []
    # bounds relative to psi0 repeat with a box's pi flip and with every cylinder sector
    period = 2 * math.pi / cylinder_sectors if target.shape == "cylinder" else math.pi
    memo: dict[tuple, tuple | str] = {}
    # what does not depend on the family: (label, psi0, width, yaw half range or why not)
    fits = []
    for label, psi0, half in _symmetries(target, yaw_tolerance, int(cylinder_sectors)):
        width = _width(target, psi0)
        # turning may widen the object by a tenth of the room it leaves at the fingertips:
        # the rest lets it go deeper, where the fingers narrow
        fits.append((label, psi0, width, _too_wide(width, gripper, floor) if width > usable
                     else _fitting_half_range(target, psi0, half,
                                              width + _TURN_SHARE * (usable - width))))
    for family in families:
        tilt = (-max_tilt, max_tilt) if family == "top" else (0.0, max_tilt)
        for label, psi0, width, dpsi in fits:
            name = f"{family}@{label}"
            if isinstance(dpsi, str):
                rejected.append(Rejection(family, name, dpsi))
                continue
            key = (family, round(math.remainder(psi0, period), 9), dpsi)
            if key not in memo:
                memo[key] = _tilt_bounds(target, gripper, family, psi0, dpsi, tilt,
                                         object_margin, floor)
            b = memo[key]
            if isinstance(b, str):
                rejected.append(Rejection(family, name, b))
                continue
            lo, hi = b[0].copy(), b[1].copy()
            lo[0], hi[0] = psi0 - dpsi, psi0 + dpsi
            nominal = np.clip(np.array([psi0, 0.0, 0.0, 0.0]), lo, hi)
            depth = _finger_depth(target, gripper, family, psi0, lo, hi)
            for flipped in ((False, True) if family == "side" else (False,)):
                out.append(Variant(family, name + ("/up" if flipped else ""), psi0, lo, hi,
                                   nominal, width, flipped, depth, floor,
                                   clearance_model(target, gripper, family, psi0)))
    return out, rejected


def _too_wide(width: float, gripper: Gripper, floor: float) -> str:
    opening = gripper.max_opening * 1e3
    return (f"too wide: {width * 1e3:.1f} mm across the fingers > the {opening:.0f} mm opening "
            f"minus {floor * 1e3:.1f} mm clearance floor per side "
            f"({gripper.widest(floor) * 1e3:.1f} mm)")
