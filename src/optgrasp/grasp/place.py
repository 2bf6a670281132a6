"""``plan_place``: where to put a held object down, chosen by the grasp planner's cost.

The object is held rigidly: its box frame in the tool frame (``T_tool_object``) is known
from the grasp. A place pose stands it upright (its z along base z) at a position and yaw
on a :class:`PlaceRegion` (a rectangle of the table, or a bin it is released above). Every
position of a grid over the region and every yaw is a candidate; each is solved with the
planner's IK (:class:`~optgrasp.grasp.warmstart.WarmStarter`) and scored with the grasp
objective's terms (:class:`~optgrasp.grasp.settings.GraspWeights`: the thesis' joint cost,
travel from ``q_current``, joint limits) plus a clearance term to the other objects'
boxes; a hard ``margin`` keeps the object's footprint (and the arm at the place, pre-place
and retreat) clear of every other box, so nothing is ever put or dropped on top of another
object. The cheapest candidate whose pre-place (above it) and retreat (backed off along
the approach) are also solved wins. Poses are 4x4 in the robot's base frame; metres, rad.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from enum import StrEnum

import coal
import numpy as np
from numpy.typing import NDArray

from optgrasp.collision import geometry as col
from optgrasp.collision.selfcollision import self_contact
from optgrasp.errors import InvalidInput
from optgrasp.grasp.gripper import JUSTINA_GRIPPER, Gripper
from optgrasp.grasp.settings import GraspWeights, PlannerSettings
from optgrasp.grasp.warmstart import WarmStarter
from optgrasp.ik.cost import thesis_cost
from optgrasp.poses import check_pose

REGION_KINDS = ("table", "bin")
#: how far (m) a table region's surface may lie off the table top
SURFACE_TOLERANCE = 0.02


class PlaceStatus(StrEnum):
    """Outcome of :func:`plan_place`."""

    OK = "ok"
    UNREACHABLE = "unreachable"      # no candidate has an arm configuration
    OCCUPIED = "occupied"            # every spot of the region is too near another object
    COLLISION = "collision"          # the arm would touch another object at every spot


@dataclass(frozen=True)
class PlaceRegion:
    """Where objects may be put: a ``size`` (x, y; m) rectangle centred at ``centre``
    (base frame; its z the surface height) turned by ``yaw`` (rad) about z.

    ``kind`` "table": the object is set down on the surface; "bin": a box bin whose
    floor is the surface and whose walls are ``wall_height`` high, the object released
    with its bottom ``drop_height`` above the rim. ``name`` labels it in reports."""

    centre: tuple[float, float, float]
    size: tuple[float, float]
    yaw: float = 0.0
    kind: str = "table"
    wall_height: float = 0.0
    drop_height: float = 0.0
    name: str = "table"

    def __post_init__(self) -> None:
        c = np.asarray(self.centre, float)
        s = np.asarray(self.size, float)
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise InvalidInput(f"PlaceRegion.centre must be a finite (x, y, z) in m, "
                               f"got {self.centre!r}")
        if s.shape != (2,) or not np.all(np.isfinite(s)) or np.any(s <= 0):
            raise InvalidInput(f"PlaceRegion.size must be two lengths > 0 m, got {self.size!r}")
        if self.kind not in REGION_KINDS:
            raise InvalidInput(f"PlaceRegion.kind must be one of {REGION_KINDS}, "
                               f"got {self.kind!r}")
        for name in ("yaw", "wall_height", "drop_height"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v)) or \
                    (name != "yaw" and v < 0):
                raise InvalidInput(f"PlaceRegion.{name} must be a finite number"
                                   f"{'' if name == 'yaw' else ' >= 0 m'}, got {v!r}")
        object.__setattr__(self, "centre", tuple(float(v) for v in c))
        object.__setattr__(self, "size", tuple(float(v) for v in s))

    @property
    def frame(self) -> NDArray[np.float64]:
        """4x4 pose of the region's centre on its surface (z up)."""
        T = np.eye(4)
        T[:3, :3] = _rot_z(self.yaw)
        T[:3, 3] = self.centre
        return T

    def walls(self, thickness: float = 0.01) -> tuple[col.BoxObstacle, ...]:
        """A bin's floor slab (under the surface) and four walls as boxes (base frame);
        none for a table region."""
        if self.kind != "bin":
            return ()
        sx, sy = self.size
        h, t = self.wall_height, thickness
        parts = [((0.0, 0.0, -t / 2), (sx + 2 * t, sy + 2 * t, t))]
        if h > 0:
            parts += [((s * (sx + t) / 2, 0.0, h / 2), (t, sy + 2 * t, h)) for s in (-1, 1)]
            parts += [((0.0, s * (sy + t) / 2, h / 2), (sx, t, h)) for s in (-1, 1)]
        out = []
        for offset, extents in parts:
            T = self.frame
            T[:3, 3] = T[:3, :3] @ np.asarray(offset) + T[:3, 3]
            out.append(col.BoxObstacle(T, np.asarray(extents, float)))
        return tuple(out)

    def bounds(self, thickness: float = 0.01) -> col.BoxObstacle | None:
        """The box enclosing a bin's :meth:`walls` (base frame); None for a table region."""
        if self.kind != "bin":
            return None
        T = self.frame
        T[:3, 3] += T[:3, 2] * (self.wall_height - thickness) / 2
        return col.BoxObstacle(T, np.array([self.size[0] + 2 * thickness,
                                            self.size[1] + 2 * thickness,
                                            self.wall_height + thickness]))

    @property
    def release_height(self) -> float:
        """Height (m, base z) of the object's bottom when it is let go."""
        if self.kind == "bin":
            return self.centre[2] + self.wall_height + self.drop_height
        return self.centre[2] + PLACE_GAP


#: gap (m) between a set-down object's bottom and the table surface when it is released
PLACE_GAP = 0.005


@dataclass(frozen=True)
class HeldObject:
    """The object in the hand: its box ``extents`` (length, width, height; m) and its box
    frame in the tool frame ``T_tool_object`` (4x4, as at the grasp)."""

    extents: NDArray[np.float64]
    T_tool_object: NDArray[np.float64]
    name: str = "object"

    @classmethod
    def from_grasp(cls, grasp_pose, obj, name: str = "object") -> HeldObject:
        """The object ``obj`` (``.frame``, ``.extents``, base frame) held by a grasp at
        ``grasp_pose`` (the tool's 4x4 pose in the base frame)."""
        box = col.as_box(obj, "held object")
        G = check_pose(grasp_pose, "grasp_pose", tol=1e-6)
        return cls(box.extents, np.linalg.inv(G) @ box.frame, name)

    @property
    def grip_width(self) -> float:
        """Width (m) of the box along the closing direction (tool y) between the fingers."""
        R = np.asarray(self.T_tool_object, float)[:3, :3]
        return float(np.abs(R[1]) @ np.asarray(self.extents, float))

    def release_width(self, gripper: Gripper, gap: float) -> float:
        """The opening (m) that lets it go: ``gap`` wider than :attr:`grip_width`, at most
        the gripper's whole opening."""
        return min(gripper.max_opening, self.grip_width + gap)


@dataclass(frozen=True)
class PlaceSettings:
    """Settings of :func:`plan_place` (m, rad).

    ``step`` of the position grid over the region; ``yaws`` tried per position;
    ``margin``: the hard clearance of the object's footprint and of the arm to every
    other box; ``soft_clearance``: below it the clearance term grows; ``clearance``:
    that term's weight; ``approach_height``: the pre-place is that much above the place;
    ``retreat``: after the release the hand backs off this far along its approach;
    ``release_gap``: the fingers open this much wider than the object;
    ``max_candidates``: most candidates whose pre-place and retreat are solved; ``pack``:
    weight of a term that prefers snug spots (as much of the footprint's outline as can be
    against the walls of the region and the other objects, leaving room for the next: a
    bin's packing), 0 for none."""

    step: float = 0.03
    yaws: int = 16
    margin: float = 0.02
    soft_clearance: float = 0.08
    clearance: float = 0.5
    approach_height: float = 0.10
    retreat: float = 0.08
    release_gap: float = 0.02
    max_candidates: int = 40
    pack: float = 0.0

    def __post_init__(self) -> None:
        for name in ("step", "margin", "soft_clearance", "approach_height", "retreat",
                     "release_gap", "clearance", "pack"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0) or \
                    (name == "step" and v <= 0):
                raise InvalidInput(f"PlaceSettings.{name} must be a finite number "
                                   f"{'> 0' if name == 'step' else '>= 0'}, got {v!r}")
        for name in ("yaws", "max_candidates"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise InvalidInput(f"PlaceSettings.{name} must be an integer >= 1, got {v!r}")


@dataclass(frozen=True, eq=False)
class PlacePlan:
    """The chosen place: ``status`` and ``reason``; the object's pose when let go, the
    tool's place, pre-place and retreat poses (4x4, base frame) and configurations (rad);
    ``release_width`` (m) the gripper opens to; ``cost`` and its ``cost_terms``;
    ``clearance`` (m) of the footprint to the nearest other box; ``candidates`` tried."""

    status: PlaceStatus
    reason: str
    region: PlaceRegion
    object_pose: NDArray[np.float64] | None = None
    place_pose: NDArray[np.float64] | None = None
    preplace_pose: NDArray[np.float64] | None = None
    retreat_pose: NDArray[np.float64] | None = None
    q: NDArray[np.float64] | None = None
    q_preplace: NDArray[np.float64] | None = None
    q_retreat: NDArray[np.float64] | None = None
    release_width: float = 0.0
    cost: float = math.inf
    cost_terms: dict[str, float] = field(default_factory=dict)
    clearance: float = math.inf
    candidates: int = 0
    time_s: float = 0.0

    @property
    def success(self) -> bool:
        return self.status is PlaceStatus.OK

    @property
    def rest_pose(self) -> NDArray[np.float64] | None:
        """Where the object comes to rest (4x4, base frame): :attr:`object_pose` lowered
        from the release height onto the region's surface (a bin's floor); None without a
        place."""
        if self.object_pose is None:
            return None
        T = np.array(self.object_pose, float)
        T[2, 3] -= self.region.release_height - self.region.centre[2]
        return T


def _rot_z(a: float) -> NDArray[np.float64]:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def check_region_on_table(region: PlaceRegion, table) -> None:
    """InvalidInput unless a ``"table"`` ``region`` lies on ``table`` (a box:
    ``.frame``/``.extents`` or ``(frame, extents)``, base frame, its top the surface)."""
    if region.kind != "table" or table is None:
        return
    box = col.as_box(table, "table")
    top = float(box.frame[2, 3] + 0.5 * box.extents[2])
    if abs(region.centre[2] - top) > SURFACE_TOLERANCE:
        raise InvalidInput(f"place region {region.name!r} is at height {region.centre[2]:.3f} m,"
                           f" off the table top at {top:.3f} m (tolerance "
                           f"{SURFACE_TOLERANCE} m)")
    corners = np.array([[sx * region.size[0] / 2, sy * region.size[1] / 2, 0.0]
                        for sx in (-1, 1) for sy in (-1, 1)]) @ region.frame[:3, :3].T
    local = (corners + region.frame[:3, 3] - box.frame[:3, 3]) @ box.frame[:3, :3]
    out = np.abs(local[:, :2]) - 0.5 * box.extents[:2]
    if np.any(out > 1e-6):
        raise InvalidInput(f"place region {region.name!r} (centre {region.centre[:2]}, size "
                           f"{region.size}) reaches {1e3 * out.max():.0f} mm off the table "
                           f"(table {box.extents[0]:.2f} x {box.extents[1]:.2f} m at "
                           f"{box.frame[:2, 3].round(3).tolist()})")


def _check_held(held: HeldObject, gripper: Gripper) -> HeldObject:
    if not isinstance(held, HeldObject):
        raise InvalidInput(f"held_object must be a HeldObject, got {type(held).__name__}")
    T = check_pose(held.T_tool_object, "held_object.T_tool_object", tol=1e-6)
    e = np.asarray(held.extents, float)
    if e.shape != (3,) or not np.all(np.isfinite(e)) or np.any(e <= 0):
        raise InvalidInput(f"held_object.extents must be three sizes > 0 m, got {held.extents!r}")
    held = HeldObject(e, T, held.name)
    if held.grip_width > gripper.max_opening:
        raise InvalidInput(f"held object {held.name!r} is {held.grip_width * 1e3:.0f} mm wide "
                           f"between the fingers, wider than the gripper's opening "
                           f"{gripper.max_opening * 1e3:.0f} mm: it cannot be held")
    return held


def _spots(region: PlaceRegion, held: HeldObject, settings: PlaceSettings):
    """Candidate object poses (N, 4, 4) upright on ``region``: grid positions x yaws whose
    footprint fits inside the region."""
    half = 0.5 * np.asarray(held.extents, float)
    z = region.release_height + half[2]
    nx = int((region.size[0] / 2) // settings.step)
    ny = int((region.size[1] / 2) // settings.step)
    xs = np.arange(-nx, nx + 1) * settings.step  # the centre always among them
    ys = np.arange(-ny, ny + 1) * settings.step
    out = []
    for k in range(settings.yaws):
        yaw = 2.0 * math.pi * k / settings.yaws  # the hand's approach turns with it
        R = _rot_z(region.yaw + yaw)
        # half extent of the turned footprint along the region's axes
        reach = np.abs(_rot_z(yaw)[:2, :2]) @ half[:2]
        for x in xs:
            for y in ys:
                if abs(x) + reach[0] > region.size[0] / 2 + 1e-9 or \
                        abs(y) + reach[1] > region.size[1] / 2 + 1e-9:
                    continue
                T = np.eye(4)
                T[:3, :3] = R
                T[:3, 3] = region.frame[:3, :3] @ (x, y, 0.0) + (*region.centre[:2], z)
                out.append(T)
    return np.array(out).reshape(-1, 4, 4)


def footprint_clearance(pose, extents, boxes) -> float:
    """Smallest horizontal gap (m) between an upright box (``pose`` 4x4, ``extents``) and
    ``boxes`` (BoxObstacle), every box stretched over all heights, so that a box above or
    below another counts as touching it (negative: their footprints overlap)."""
    tall = 100.0
    mine = coal.Box(float(extents[0]), float(extents[1]), tall)
    T = coal.Transform3s(np.asarray(pose)[:3, :3], np.asarray(pose)[:3, 3])
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    req.enable_signed_distance = True
    best = math.inf
    for b in boxes:
        other = coal.Box(float(b.extents[0]), float(b.extents[1]), tall)
        res.clear()
        d = coal.distance(mine, T, other, coal.Transform3s(b.frame[:3, :3], b.frame[:3, 3]),
                          req, res)
        best = min(best, float(d))
    return best


def box_distance(pose, extents, box: col.BoxObstacle) -> float:
    """Signed distance (m) between a box (``pose`` 4x4, ``extents``) and ``box``."""
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    req.enable_signed_distance = True
    P = np.asarray(pose, float)
    return float(coal.distance(coal.Box(*map(float, extents)),
                               coal.Transform3s(P[:3, :3], P[:3, 3]),
                               coal.Box(*map(float, box.extents)),
                               coal.Transform3s(box.frame[:3, :3], box.frame[:3, 3]), req, res))


def _cost(robot, q, q_current, weights: GraspWeights, gap: float,
          settings: PlaceSettings, snug: float = 0.0) -> dict[str, float]:
    """The grasp objective's joint, travel and limit terms at ``q``, the clearance term and,
    with ``settings.pack``, the packing term of the spot's ``snug`` (0: its outline against
    walls and other objects all round .. 1: free all round)."""
    lo, hi = np.asarray(robot.lower, float), np.asarray(robot.upper, float)
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    terms = {"joint": float(thesis_cost(q, weights.joint)),
             "limits": weights.limits * float(np.mean(((q - mid) / half) ** 4))}
    if q_current is not None:
        terms["travel"] = weights.travel * float(np.sum((q - q_current) ** 2))
    short = max(0.0, settings.soft_clearance - gap) / max(settings.soft_clearance, 1e-9)
    terms["clearance"] = settings.clearance * short ** 2
    if settings.pack:
        terms["pack"] = settings.pack * snug
    return terms


def _arm_clearance(robot, configurations, boxes) -> tuple[float, str]:
    """Smallest clearance (m) of the arm's shapes at ``configurations`` to ``boxes``, and the
    shape; (inf, "") without boxes or without collision geometry."""
    if not boxes or col.arm_geometry_unavailable(robot):
        return math.inf, ""
    geom = col.arm_geometry(robot)
    poses = geom.poses(np.asarray(configurations))
    best, name = math.inf, ""
    for b in boxes:
        d, _, k = col.clearance(b, geom.shapes, poses)
        if d < best:
            best, name = d, geom.shapes[k].name
    return best, name


def _down_and_out(q_pre, q, q_ret, n: int = 8) -> NDArray[np.float64]:
    """Configurations (rad) along the straight joint-space lines the place and the retreat
    move on (pre-place -> place -> retreat), ``n`` per line, ends included."""
    s = np.linspace(0.0, 1.0, n)[:, None]
    return np.concatenate([q_pre + s * (q - q_pre), q + s[1:] * (q_ret - q)])


def _shifted(T, offset) -> NDArray[np.float64]:
    out = np.array(T, float)
    out[:3, 3] += offset
    return out


def _other_boxes(scene, exclude, obstacles) -> list[col.BoxObstacle]:
    boxes = [col.as_box(b, f"obstacles[{i}]") for i, b in enumerate(obstacles)]
    if scene is None:
        return boxes
    if getattr(scene, "frame", "base") != "base":
        raise InvalidInput(f"scene must be in the base frame, got {scene.frame!r}")
    return boxes + [col.as_box(o, f"scene object {i}") for i, o in enumerate(scene.objects)
                    if i != exclude]


def plan_place(robot, held_object: HeldObject, scene, region: PlaceRegion, *,
               exclude: int | None = None, obstacles=(), table=None, q_current=None,
               weights: GraspWeights | None = None, gripper: Gripper | None = None,
               settings: PlaceSettings | None = None) -> PlacePlan:
    """The cheapest upright, reachable place of ``held_object`` on ``region`` clear of
    every other box: ``scene``'s objects (base frame; but ``exclude``, the held one's
    index) and ``obstacles`` (``.frame``/``.extents`` boxes, e.g. what is already in a
    bin). ``table`` (a box, base frame) lets a table region be checked to lie on it, and
    keeps an object released into a bin clear of the table;
    ``q_current`` (rad) is where the arm is. Bad input (a region off the table, an object
    wider than the gripper opens) raises :class:`InvalidInput`; a region without a free
    reachable spot gives a plan with its status and reason."""
    t0 = time.perf_counter()
    if not isinstance(region, PlaceRegion):
        raise InvalidInput(f"region must be a PlaceRegion, got {type(region).__name__}")
    gripper = JUSTINA_GRIPPER if gripper is None else gripper
    weights = GraspWeights() if weights is None else weights
    settings = PlaceSettings() if settings is None else settings
    if not isinstance(settings, PlaceSettings):
        raise InvalidInput(f"settings must be a PlaceSettings, got {type(settings).__name__}")
    held = _check_held(held_object, gripper)
    check_region_on_table(region, table)
    if q_current is not None:
        q_current = robot.check_q(q_current, "q_current")
    boxes = _other_boxes(scene, exclude, obstacles)
    spots = _spots(region, held, settings)
    if len(spots) == 0:
        raise InvalidInput(f"held object {held.name!r} ({np.round(held.extents, 3).tolist()} m)"
                           f" does not fit in place region {region.name!r} of size "
                           f"{region.size} m")
    if region.kind == "bin" and table is not None:  # a bin beside the table: clear of it
        top = col.as_box(table, "table")
        spots = spots[[box_distance(T, held.extents, top) >= settings.margin for T in spots]]
        if len(spots) == 0:
            return PlacePlan(PlaceStatus.COLLISION, f"every spot of {region.name!r} puts "
                             f"{held.name!r} within {settings.margin * 1e3:.0f} mm of the table",
                             region, time_s=time.perf_counter() - t0)
    T_obj_tool = np.linalg.inv(held.T_tool_object)
    found, why = _best_place(robot, held, spots, T_obj_tool, boxes, q_current, weights,
                             settings, region)
    width = held.release_width(gripper, settings.release_gap)
    if isinstance(found, PlaceStatus):
        return PlacePlan(found, why, region, candidates=len(spots),
                         time_s=time.perf_counter() - t0)
    return PlacePlan(PlaceStatus.OK, "", region, release_width=width, candidates=len(spots),
                     time_s=time.perf_counter() - t0, **found)


def _open_sides(region: PlaceRegion, spots, extents, boxes, offset: float,
                spacing: float = 0.01) -> NDArray[np.float64]:
    """Fraction (N,) of each spot's footprint outline (upright, ``extents``; points
    ``spacing`` m apart along its sides, ``offset`` m outside them) that faces free floor:
    neither beyond ``region``'s edge nor over another box's footprint. 0: every side against
    a wall or an object (a packed spot), 1: free all round."""
    hx, hy = 0.5 * np.asarray(extents, float)[:2] + offset
    sides = []
    for h, other, axis in ((hx, hy, 0), (hy, hx, 1)):
        t = np.linspace(-other + offset, other - offset,
                        max(2, int(np.ceil(2 * (other - offset) / spacing)) + 1))
        for sign in (-1.0, 1.0):
            p = np.zeros((t.size, 2))
            p[:, axis], p[:, 1 - axis] = sign * h, t
            sides.append(p)
    ring = np.concatenate(sides)  # (K, 2) in the spot's frame
    pts = spots[:, None, :2, 3] + ring[None] @ np.swapaxes(spots[:, :2, :2], 1, 2)  # (N, K, 2)
    rel = pts - np.asarray(region.centre[:2])
    local = rel @ region.frame[:2, :2]
    blocked = np.any(np.abs(local) > 0.5 * np.asarray(region.size), axis=-1)
    for b in boxes:
        inb = (pts - b.frame[:2, 3]) @ b.frame[:2, :2]
        blocked |= np.all(np.abs(inb) <= 0.5 * np.asarray(b.extents[:2]), axis=-1)
    return 1.0 - blocked.mean(axis=1)


def _best_place(robot, held: HeldObject, spots, T_obj_tool, boxes, q_current,
                weights: GraspWeights, settings: PlaceSettings, region: PlaceRegion):
    """The cheapest feasible spot as PlacePlan fields, or (status, reason) of the failure."""
    walls = region.walls()
    gaps = np.array([footprint_clearance(T, held.extents, boxes) for T in spots])
    # packing: the share of the outline that faces free floor (just beyond the margin and
    # half a grid step, the most a grid spot can stand off a snug one)
    snug = _open_sides(region, spots, held.extents, boxes, settings.margin + 0.5 * settings.step)
    free = np.flatnonzero(gaps >= settings.margin)
    if free.size == 0:
        return PlaceStatus.OCCUPIED, (
            f"no spot of the region keeps {held.name!r} {settings.margin * 1e3:.0f} mm from the "
            f"other objects (best {gaps.max() * 1e3:.0f} mm): it would go on or against one")
    planner = PlannerSettings()
    warm = WarmStarter(robot, planner, weights.joint, search="golden")
    max_change = planner.max_posture_change
    scored = []
    for i in free:
        tool = spots[i] @ T_obj_tool
        res = warm.ik(tool, q_current)
        if res.success and robot.within_limits(res.q, tol=1e-9):
            terms = _cost(robot, res.q, q_current, weights, gaps[i], settings, snug[i])
            scored.append((sum(terms.values()), int(i), tool, res.q, terms))
    if not scored:
        return PlaceStatus.UNREACHABLE, (
            f"no arm configuration reaches any of the {free.size} free spots of the region "
            f"with {held.name!r} upright")
    scored.sort(key=lambda s: s[0])
    last = "no candidate"
    for cost, i, tool, q, terms in scored[: settings.max_candidates]:
        pre = _shifted(tool, (0.0, 0.0, settings.approach_height))
        ret = _shifted(tool, -settings.retreat * tool[:3, 2])
        r_pre, r_ret = warm.ik(pre, q), warm.ik(ret, q)
        if not (r_pre.success and r_ret.success):
            last = "the pre-place or the retreat is out of reach"
            continue
        change = max(np.max(np.abs(r_pre.q - q)), np.max(np.abs(r_ret.q - q)))
        if change > max_change:
            last = f"the pre-place or the retreat needs another posture ({change:.2f} rad)"
            continue
        d, shape = _arm_clearance(robot, _down_and_out(r_pre.q, q, r_ret.q), [*boxes, *walls])
        if d < settings.margin:
            last = f"{shape} comes {d * 1e3:.1f} mm from another object"
            continue
        inside = self_contact(robot, (q, r_pre.q, r_ret.q))
        if inside:
            last = f"the arm would touch itself: {inside}"
            continue
        return dict(object_pose=spots[i], place_pose=robot.fk(q), preplace_pose=robot.fk(r_pre.q),
                    retreat_pose=robot.fk(r_ret.q), q=q, q_preplace=r_pre.q, q_retreat=r_ret.q,
                    cost=cost, cost_terms=terms, clearance=float(gaps[i])), ""
    status = PlaceStatus.COLLISION if last.endswith("another object") else \
        PlaceStatus.UNREACHABLE
    return status, f"none of the {len(scored)} reachable spots works: last: {last}"
