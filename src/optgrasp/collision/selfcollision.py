"""Self-collision of the planned arm with the torso, the head, the other arm and itself.

The URDF's collision geometry is read through pinocchio's ``GeometryModel``.
Shapes on the planned arm's links move with ``q``; every other shape (base,
torso, head, the other arm and the fingers' rest) stays where the robot's model
locks its joints: zero, within the limits, unless ``load_robot(locked=...)``
says otherwise. Link pairs listed in the robot's SRDF (``<urdf stem>.srdf``,
``<disable_collisions>``: adjacent links and pairs that cannot meet within the
joint limits) are never tested; without an SRDF only adjacent links are skipped.
A pair's distance comes from coal, evaluated only where a cheap lower bound
(:mod:`optgrasp.collision.selfbounds`, generated C) says it could matter. Base frame, metres;
a negative distance is a penetration depth.
"""

from __future__ import annotations

import weakref
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from optgrasp.collision.geometry import ArmGeometry, Shape, _shape, arm_geometry
from optgrasp.collision.selfbounds import PairBounds, bound_function
from optgrasp.errors import InvalidInput, ModelError
from optgrasp.robot import Robot

#: smallest distance (m) between two of the robot's own links the motion checks accept:
#: above coal's tolerance and below the 4.7 mm of the zero (rest) posture's hand to the torso;
#: not measured on the robot
SELF_MARGIN = 0.002


@dataclass(frozen=True, eq=False)
class SelfDistances:
    """Result of :meth:`SelfCollision.distances` for ``n`` configurations: ``distance`` (n,)
    the smallest signed distance (m) over the checked pairs, exact below the cutoff and a
    lower bound at or above it; ``pair`` (n,) the index into :attr:`SelfCollision.pairs`
    of the pair it belongs to (-1 when no pair is checked)."""

    distance: NDArray[np.float64]
    pair: NDArray[np.int64]
    pairs: tuple[tuple[str, str], ...]

    def names(self, i: int) -> tuple[str, str] | None:
        """Link names ``(arm link, other link)`` of configuration ``i``'s closest pair."""
        k = int(self.pair[i])
        return None if k < 0 else self.pairs[k]


def adjacent_links(model: pin.Model, links: list[str]) -> set[tuple[str, str]]:
    """Sorted pairs of ``links`` (links with geometry) joined by one joint in ``model``'s tree,
    links without geometry between them skipped toward the root."""
    def parent(name: str) -> str | None:
        f = model.frames[model.getFrameId(name, pin.BODY)].parentFrame
        while f > 0 and model.frames[f].type != pin.BODY:
            f = model.frames[f].parentFrame
        return model.frames[f].name if f > 0 else None

    out = set()
    for child in links:
        p = parent(child)
        while p is not None and p not in links:
            p = parent(p)
        if p is not None:
            out.add((min(p, child), max(p, child)))
    return out


def read_srdf(path: Path) -> dict[tuple[str, str], str]:
    """The ``<disable_collisions>`` of an SRDF file: sorted link pair -> reason."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ModelError(f"cannot read the SRDF {str(path)!r}: {exc}") from exc
    out = {}
    for el in root.iter("disable_collisions"):
        a, b = el.get("link1"), el.get("link2")
        if not a or not b:
            raise ModelError(f"{path}: <disable_collisions> needs link1 and link2, got "
                             f"{el.attrib}")
        out[(min(a, b), max(a, b))] = el.get("reason", "")
    return out


class SelfCollision:
    """Distances between the planned arm's shapes and the robot's other shapes (and its own
    non-adjacent links), vectorised over configurations ``Q`` (n, nq) of the arm."""

    def __init__(self, robot: Robot, srdf: str | Path | None = None) -> None:
        self.robot = robot
        self.arm: ArmGeometry = arm_geometry(robot)
        geom = pin.buildGeomFromUrdf(robot.full_model, str(robot.urdf), pin.COLLISION)
        fixed, self.fixed_poses = _fixed_shapes(robot, geom)
        self.shapes: tuple[Shape, ...] = self.arm.shapes + fixed
        links = list(dict.fromkeys(s.link for s in self.shapes))
        path = Path(robot.urdf).with_suffix(".srdf") if srdf is None else Path(srdf)
        if srdf is not None or path.is_file():
            self.disabled = read_srdf(path)
            unknown = {n for p in self.disabled for n in p} - {f.name for f in
                                                              robot.full_model.frames}
            if unknown:
                raise ModelError(f"{path}: unknown links {sorted(unknown)}")
        else:
            self.disabled = {p: "Adjacent" for p in adjacent_links(robot.full_model, links)}
        self.srdf = path if path.is_file() else None
        na = len(self.arm.shapes)
        pa, pb = [], []
        for i in range(na):
            for j in range(i + 1, len(self.shapes)):
                a, b = self.shapes[i], self.shapes[j]
                if a.link == b.link or (min(a.link, b.link), max(a.link, b.link)) in \
                        self.disabled or (j < na and a.joint == b.joint):
                    continue
                pa.append(i)
                pb.append(j)
        self._a, self._b = np.array(pa, dtype=int), np.array(pb, dtype=int)
        self._pair_bounds = PairBounds(bound_function(
            [s.kind for s in self.shapes], [s.radius for s in self.shapes],
            [s.half for s in self.shapes], pa, pb, self.fixed_poses, na), na)
        self.pairs: tuple[tuple[str, str], ...] = tuple(
            (self.shapes[i].link, self.shapes[j].link) for i, j in zip(pa, pb, strict=True))
        self._req = coal.DistanceRequest()
        self._req.enable_signed_distance = True
        self._res = coal.DistanceResult()

    @property
    def pair_indices(self) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Indices into :attr:`shapes` of each checked pair's two shapes (arm shape first)."""
        return self._a, self._b

    def check_q(self, Q: ArrayLike, name: str = "Q") -> NDArray[np.float64]:
        """``Q`` as a finite (n, nq) float array; a single (nq,) configuration becomes (1, nq)."""
        try:
            arr = np.asarray(Q, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidInput(f"{name} is not a numeric array of configurations") from exc
        arr = arr[None] if arr.ndim == 1 else arr
        nq = self.robot.nq
        if arr.ndim != 2 or arr.shape[1] != nq:
            raise InvalidInput(f"{name} must have shape (n, {nq}) or ({nq},) for "
                               f"{self.robot.name}'s {nq} arm joints, got shape {np.shape(Q)}")
        bad = ~np.isfinite(arr).all(axis=1)
        if bad.any():
            raise InvalidInput(f"{name} has NaN or inf in configuration(s) "
                               f"{np.flatnonzero(bad)[:5].tolist()}")
        return arr

    def poses(self, Q: NDArray[np.float64],
              arm_poses: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """Poses (n, S, 4, 4) of every shape (the arm's, then the fixed ones), base frame;
        ``arm_poses``: the arm's own, ``self.arm.poses(Q)``, when the caller has them."""
        moving = self.arm.poses(Q) if arm_poses is None else arm_poses
        fixed = np.broadcast_to(self.fixed_poses, (len(Q),) + self.fixed_poses.shape)
        return np.concatenate([moving, fixed], axis=1)

    def bounds(self, Q: ArrayLike) -> NDArray[np.float64]:
        """Lower bounds (m) of every checked pair's distance, (n, pairs)
        (:mod:`optgrasp.collision.selfbounds`)."""
        return self._pair_bounds(self.arm.poses(self.check_q(Q)))

    def pair_distance(self, P: NDArray[np.float64], k: int) -> float:
        """Exact signed distance (m) of pair ``k`` for one configuration's poses (S, 4, 4)."""
        i, j = self._a[k], self._b[k]
        Ti, Tj = P[i], P[j]
        self._res.clear()
        return float(coal.distance(
            self.shapes[i].geometry, coal.Transform3s(Ti[:3, :3], Ti[:3, 3]),
            self.shapes[j].geometry, coal.Transform3s(Tj[:3, :3], Tj[:3, 3]),
            self._req, self._res))

    def distances(self, Q: ArrayLike, cutoff: float = np.inf,
                  arm_poses: NDArray[np.float64] | None = None) -> SelfDistances:
        """Smallest distance (m) over the checked pairs for each configuration of ``Q``
        (n, nq), exact where it is below ``cutoff`` (m); where it is not, the value is a
        lower bound >= ``cutoff`` (cheaper: coal runs only on pairs that may be that close).
        ``arm_poses`` (n, len(arm.shapes), 4, 4): ``self.arm.poses(Q)`` when the caller has
        them (not computed again)."""
        Q = self.check_q(Q)
        n = len(Q)
        if self._a.size == 0:
            return SelfDistances(np.full(n, np.inf), np.full(n, -1), self.pairs)
        if arm_poses is not None and np.shape(arm_poses) != (n, len(self.arm.shapes), 4, 4):
            raise InvalidInput(f"arm_poses must have shape ({n}, {len(self.arm.shapes)}, 4, 4) "
                               f"for {n} configurations, got {np.shape(arm_poses)}")
        arm_poses = self.arm.poses(Q) if arm_poses is None else arm_poses
        bound = self._pair_bounds(arm_poses)
        dist = bound.min(axis=1)
        pair = bound.argmin(axis=1)
        close = np.flatnonzero(dist < cutoff)
        if close.size:
            P = self.poses(Q[close], arm_poses[close])
            for k, i in enumerate(close):
                dist[i], pair[i] = self._exact_min(P[k], bound[i], cutoff)
        return SelfDistances(dist, pair, self.pairs)

    def _exact_min(self, P: NDArray[np.float64], bound: NDArray[np.float64],
                   cutoff: float) -> tuple[float, int]:
        best, where = np.inf, -1
        order = np.argsort(bound)
        for k in order:
            if bound[k] >= min(best, cutoff):
                if bound[k] < best:  # stopped by the cutoff: report the bound
                    best, where = float(bound[k]), int(k)
                break
            d = self.pair_distance(P, int(k))
            if d < best:
                best, where = d, int(k)
        return best, where

    def clear(self, Q: ArrayLike, margin: float = 0.0,
              arm_poses: NDArray[np.float64] | None = None) -> NDArray[np.bool_]:
        """Whether each configuration of ``Q`` keeps every checked pair at least ``margin``
        (m) apart: (n,) bools (``arm_poses`` as :meth:`distances` takes them)."""
        return self.distances(Q, cutoff=margin, arm_poses=arm_poses).distance >= margin

    def why(self, q: ArrayLike, margin: float = 0.0) -> str:
        """Why ``q`` (nq,) is not clear by ``margin`` (m), e.g. ``"right_arm_link5 is 4.0 mm
        into torso_link"``; empty when it is clear."""
        r = self.distances(self.check_q(q, "q")[:1], cutoff=max(margin, 0.0) + 1e-9)
        d, names = float(r.distance[0]), r.names(0)
        if names is None or d >= margin:
            return ""
        a, b = names
        if d < 0.0:
            return f"{a} is {-d * 1e3:.1f} mm into {b}"
        return f"{a} is {d * 1e3:.1f} mm from {b} (margin {margin * 1e3:.1f} mm)"


def _fixed_shapes(robot: Robot, geom: pin.GeometryModel
                  ) -> tuple[tuple[Shape, ...], NDArray[np.float64]]:
    """Shapes on links the arm's joints do not move, with their poses (S, 4, 4), base frame."""
    full, red = robot.full_model, robot.model
    q0 = np.zeros(robot.nq)
    shapes, poses = [], []
    for go in geom.geometryObjects:
        frame = full.frames[go.parentFrame]
        if not red.existFrame(frame.name):
            continue
        if red.frames[red.getFrameId(frame.name)].parentJoint != 0:
            continue  # moved by the arm: an ArmGeometry shape
        local = (frame.placement.inverse() * go.placement).homogeneous
        shapes.append(_shape(go, frame.name, -1, local))
        poses.append(robot.frame_pose(frame.name, q0) @ local)
    return tuple(shapes), np.array(poses).reshape(-1, 4, 4)


_SELF: weakref.WeakKeyDictionary[Robot, SelfCollision] = weakref.WeakKeyDictionary()


def self_collision(robot: Robot) -> SelfCollision:
    """The self-collision check of ``robot``'s arm, built once per robot."""
    sc = _SELF.get(robot)
    if sc is None:
        sc = _SELF[robot] = SelfCollision(robot)
    return sc


#: robots whose self-collision check cannot be built, with the reason
_NO_SELF: weakref.WeakKeyDictionary[Robot, str] = weakref.WeakKeyDictionary()


def self_collision_unavailable(robot: Robot) -> str | None:
    """Why ``robot`` has no self-collision check (e.g. mesh collision geometry, which only
    boxes, cylinders, capsules and spheres replace), or None when :func:`self_collision`
    works for it."""
    if robot not in _NO_SELF:
        try:
            self_collision(robot)
            return None
        except (InvalidInput, ValueError, RuntimeError) as exc:
            _NO_SELF[robot] = " ".join(str(exc).split())
    return _NO_SELF[robot]


def self_contact(robot: Robot, configurations, margin: float = SELF_MARGIN,
                 arm_poses: NDArray[np.float64] | None = None) -> str:
    """Why one of ``configurations`` (k, nq; rad) brings the arm closer than ``margin`` (m)
    to the robot's own links, e.g. "right_arm_link5 is 6.7 mm into torso_link"; "" when
    none does or the robot has no self-collision check. ``arm_poses``: the poses of
    :func:`~optgrasp.collision.geometry.arm_geometry`'s shapes at the configurations, when
    the caller has them."""
    if self_collision_unavailable(robot) is not None:
        return ""
    sc = self_collision(robot)
    Q = np.atleast_2d(np.asarray(configurations, dtype=float))
    ok = sc.clear(Q, margin, arm_poses)
    return "" if ok.all() else sc.why(Q[int(np.flatnonzero(~ok)[0])], margin)
