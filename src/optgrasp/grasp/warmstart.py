"""Warm starts for the grasp NLP: in-limit grasp, pre-grasp and lift configurations.

For each variant the nominal grasp is tried first (closed-form IK of the
grasp pose, then of the pre-grasp and lift poses seeded near it); when the
NLP finds no grasp from those, a family searches a small grid of its
parameters (tilts, yaw, grasp heights, offsets), a bounded number of IK
calls per family. With ``search="golden"`` (what the planner uses) the closed
form runs the compiled golden-section search, and poses known together (every
variant's nominal grasp, a pre-grasp with its lift, a stretch of a variant's
grid) are solved together in one mapped call of the compiled search. A complete
start is itself a feasible grasp: the planner keeps it when the NLP does not
improve on it. Poses are 4x4 in the base frame, joint values in rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from optgrasp.grasp import candidates as cand
from optgrasp.grasp.target import GraspTarget
from optgrasp.ik.cost import CostWeights
from optgrasp.ik.justina_search import INFEASIBLE
from optgrasp.ik.solve import get_solver, has_geometric

#: grid poses solved together in one batch (the search stops at the first complete start,
#: so a batch solves at most this many poses the sequential order would not have reached)
GRID_CHUNK = 16


@dataclass(frozen=True, eq=False)
class Start:
    """A variant, its parameters ``theta`` and configurations; ``complete`` when all three
    configurations were found (else ``q_pre``/``q_lift`` repeat ``q``); ``cost`` of ``q``."""

    variant: cand.Variant
    theta: NDArray[np.float64]
    q: NDArray[np.float64]
    q_pre: NDArray[np.float64]
    q_lift: NDArray[np.float64]
    cost: float
    complete: bool


def offset_poses(target: GraspTarget, G: NDArray, backoff: float, lift: float):
    """Pre-grasp (``backoff`` m back along the approach) and lift (``lift`` m up the object's z
    axis, the table normal) poses of the grasp pose ``G``."""
    P = G.copy()
    P[:3, 3] -= backoff * G[:3, 2]
    L = G.copy()
    L[:3, 3] += lift * target.frame[:3, 2]
    return P, L


@dataclass(frozen=True)
class _Solved:
    """What the starter keeps of one IK answer: ``q`` (rad), its thesis ``cost``."""

    success: bool
    q: NDArray[np.float64] | None
    cost: float


_FAILED = _Solved(False, None, math.inf)


class WarmStarter:
    """Closed-form IK (Justina) or a few NLP IK starts (other arms) for grasp triples.

    ``search`` is the geometric solver's search: ``"grid"`` (the sampled one, the default)
    or ``"golden"`` (compiled, with batches of poses solved in one call)."""

    def __init__(self, robot, settings, weights: CostWeights, search: str = "grid") -> None:
        tol = {"position_tolerance": settings.position_tolerance,
               "orientation_tolerance": settings.orientation_tolerance}
        self.robot, self._tol = robot, tol
        self.batched = has_geometric(robot) and search == "golden"
        if has_geometric(robot):
            self._options = {"search": search, "n_samples": 32, "rescue_levels": 4}
            # the grid's many out-of-limit poses: one rescue level instead of four (the same
            # result whenever it finds one; it misses about 0.3 % of the feasible grid poses)
            self._grid_options = {**self._options, "rescue_levels": 1}
            self.solver = get_solver(robot, "geometric", **self._options, **tol)
            self.grid_solver = get_solver(robot, "geometric", **self._grid_options, **tol)
            self._search_weights = self.solver.search_inputs(weights)
        else:
            self.solver = get_solver(robot, "nlp", restarts=4, compile=settings.compile, **tol)
            self.grid_solver = self.solver
        self.settings = settings
        self.weights = weights
        self.near = CostWeights(weights.alpha, weights.joint, weights.reference, seed_weight=10.0)
        self.calls = 0
        self._memo: dict[tuple, object] = {}
        self._grids: dict[cand.Variant, NDArray[np.float64]] = {}

    def with_settings(self, settings) -> WarmStarter:
        """A starter for other ``settings`` (same tolerances) sharing this one's solver and
        its solved poses: the same grasp pose is not solved twice for one object."""
        other = object.__new__(WarmStarter)
        other.__dict__.update(self.__dict__)
        other.settings, other.calls = settings, 0
        return other

    def ik(self, T, seed=None, grid: bool = False):
        """The solver's result for ``T`` (near ``seed``; ``grid``: the grid search's solver),
        solved once per pose and seed. ``calls`` counts every request, repeated or not, so
        budgets do not change."""
        self.calls += 1
        key = (np.asarray(T, float).tobytes(),
               None if seed is None else np.asarray(seed, float).tobytes(), grid)
        res = self._memo.get(key)
        if res is None:
            solver = self.grid_solver if grid else self.solver
            res = self._memo[key] = solver.solve(
                T, seed, self.near if seed is not None else self.weights, validate=False)
        return res

    def ik_many(self, poses, seeds=None, grid: bool = False, count: bool = True,
                seeded=None) -> list:
        """:meth:`ik` of each pose of ``poses`` (N, 4, 4), near the matching row of
        ``seeds`` (N, nq) when given (``seeded`` (N,) bools: only the rows it marks, the
        others unseeded); the poses not solved yet go in one batch (with the golden search;
        else one by one). ``count``: add N to ``calls`` (else the caller counts the ones it
        uses)."""
        poses = np.asarray(poses, float)
        if count:
            self.calls += len(poses)
        use = np.zeros(len(poses), bool) if seeds is None else (
            np.ones(len(poses), bool) if seeded is None else np.asarray(seeded, bool))
        keys = [(T.tobytes(), np.asarray(seeds[i], float).tobytes() if use[i] else None,
                 grid) for i, T in enumerate(poses)]
        todo = [i for i, k in enumerate(keys) if k not in self._memo]
        if not self.batched:
            solver = self.grid_solver if grid else self.solver
            for i in todo:
                self._memo[keys[i]] = solver.solve(
                    poses[i], seeds[i] if use[i] else None,
                    self.near if use[i] else self.weights, validate=False)
        elif todo:
            sub = None if seeds is None else np.asarray(seeds, float)[todo]
            for i, r in zip(todo, self._golden(poses[todo], sub, use[todo]), strict=True):
                self._memo[keys[i]] = r
        return [self._memo[k] for k in keys]

    def _golden(self, poses, seeds, seeded) -> list[_Solved]:
        """The compiled golden-section search of ``poses`` (N, 4, 4) in one mapped call,
        only on those whose wrist centre may be in reach; the rows ``seeded`` (N,) marks
        near their row of ``seeds``, the others unseeded. A pose it finds no in-limit
        configuration for fails: unlike ``solve_ik`` it does not go on to the grid search
        (that found one for 7 of 624 such poses on 70 benchmark scenes, and leaving it out
        changed none of the 700 plans of the grasp benchmark; the planner searches a grid
        of the grasp parameters when no start exists). The search's configurations are
        exact (on 1,877 of them from 210 benchmark objects, the URDF's FK put the tool at
        most 5e-16 m and 8e-14 rad from the pose), so they are not posed again here: the
        planner checks every candidate's poses by FK."""
        n = len(poses)
        out = [_FAILED] * n
        T_dh = self.solver.to_dh_batch(poses)
        idx = np.flatnonzero(self.solver.may_reach_batch(T_dh))
        if idx.size == 0:
            return out
        if idx.size < n:
            T_dh = T_dh[idx]
        near = np.asarray(seeded, bool)[idx]
        # an unseeded row's seed is not read (its seed weight is zero)
        sc = np.zeros((7, idx.size)) if seeds is None else np.asarray(seeds, float)[idx].T
        Q, score, length, cost = self._search(T_dh, sc, near * self.near.seed_weight)
        good = (length > 0.0) & (score < INFEASIBLE)
        for j, c in zip(np.flatnonzero(good).tolist(), cost[good].tolist(), strict=True):
            out[idx[j]] = _Solved(True, Q[j], c)
        return out

    def _search(self, T_dh, seeds, sw):
        """The geometric solver's compiled search of ``T_dh`` (K, 4, 4; DH frame 0) with the
        starter's joint weights, near ``seeds`` (7, K) with the seed weights ``sw`` (K,):
        ``q`` (K, 7) in the limits, ``score``, ``length`` and the thesis ``cost`` (K,)."""
        w, r = self._search_weights
        return self.solver.search_batch(T_dh, w, r, seeds, sw, with_cost=True)

    def _grid(self, v: cand.Variant) -> NDArray[np.float64]:
        """:func:`_grid` of ``v``, computed once per variant (shared with
        :meth:`with_settings`' starters)."""
        g = self._grids.get(v)
        if g is None:
            g = self._grids[v] = _grid(v)
        return g

    def grasp(self, target: GraspTarget, v: cand.Variant, theta, grid: bool = False):
        """Closed-form IK of the grasp pose at ``theta`` (an IKResult)."""
        return self.ik(cand.grasp_pose(target, v.family, theta, v.flipped), grid=grid)

    def _near(self, poses, q, unseeded=()) -> list:
        """IK of each pose near ``q``, None where it fails or needs a posture change; the
        poses ``unseeded`` are solved in the same batch, unseeded and uncounted, for a later
        :meth:`ik_many` to find solved."""
        out = []
        q = np.asarray(q, float)
        k = len(poses)
        both = np.stack(list(poses) + list(unseeded))
        self.calls += k
        solved = self.ik_many(both, np.broadcast_to(q, (len(both), q.size)), count=False,
                              seeded=np.arange(len(both)) < k)
        for r in solved[:k]:
            ok = r.success and float(np.abs(r.q - q).max()) <= self.settings.max_posture_change
            out.append(r.q if ok else None)
        return out

    def complete(self, target: GraspTarget, v: cand.Variant, theta, res) -> Start:
        """The start at ``theta`` from the solved grasp IK ``res``: pre-grasp and lift too.
        When they are not near the grasp configuration, the grasp is solved again near the
        pre-grasp's own best configuration (another IK branch)."""
        s = self.settings
        G = cand.grasp_pose(target, v.family, theta, v.flipped)
        P, L = offset_poses(target, G, s.backoff(v), s.lift_height)
        # the pre-grasp alone, which the fall-back below needs three times in four, is
        # solved in the same batch
        out = self._near((P, L), res.q, unseeded=(P,))
        if any(q is None for q in out):
            pre = self.ik_many([P])[0]
            again = self.ik_many([G], [pre.q])[0] if pre.success else None
            if again is not None and again.success:
                other = self._near((P, L), again.q)
                if all(q is not None for q in other):
                    res, out = again, other
        complete = all(q is not None for q in out)
        return Start(v, np.asarray(theta, float), res.q, out[0] if out[0] is not None else res.q,
                     out[1] if out[1] is not None else res.q, res.cost, complete)

    def triple(self, target: GraspTarget, v: cand.Variant, theta,
               grid: bool = False) -> Start | None:
        """The start at ``theta``; None when the grasp pose itself has no IK solution."""
        res = self.grasp(target, v, theta, grid)
        return self.complete(target, v, theta, res) if res.success else None

    def search(self, target: GraspTarget, variants: list[cand.Variant], families,
               every: bool = False) -> dict[str, list[Start]]:
        """Starts per family at the variants' nominal parameters, complete ones first,
        cheapest first: every variant's grasp pose is solved, and the cheapest are completed
        (pre-grasp and lift) until one is complete (``every``: all of them)."""
        solved: dict[str, list] = {f: [] for f in families}
        poses = _nominal_poses(target, variants)
        for v, res in zip(variants, self.ik_many(poses) if len(poses) else [], strict=True):
            if res.success:
                solved[v.family].append((res.cost, v, res))
        starts: dict[str, list[Start]] = {f: [] for f in families}
        for family in families:
            for _, v, res in sorted(solved[family], key=lambda t: t[0]):
                st = self.complete(target, v, v.nominal, res)
                starts[family].append(st)
                if st.complete and not every:
                    break
            starts[family].sort(key=lambda s: (not s.complete, s.cost))
        return starts

    def grid_search(self, target: GraspTarget, variants: list[cand.Variant], family: str,
                    tried: list[Start], budget: int = 120) -> list[Start]:
        """Starts of ``family`` off the nominal parameters (the grid of :func:`_grid`), up
        to the first complete one or ``budget`` IK calls; variants whose nominal grasp
        pose was reachable are searched first."""
        used = self.calls
        mine = [v for v in variants if v.family == family]
        mine.sort(key=lambda v: not any(s.variant is v for s in tried))
        out: list[Start] = []
        for v in mine:
            thetas = self._grid(v)
            for k0 in range(0, len(thetas), GRID_CHUNK):
                chunk = thetas[k0:k0 + GRID_CHUNK]
                room = budget - (self.calls - used)
                if room <= 0:
                    return out
                chunk = chunk[:room]     # at most the poses the budget lets it try
                solved = self.ik_many(cand.grasp_poses(target, v.family, np.array(chunk),
                                                       v.flipped), grid=True, count=False)
                for theta, res in zip(chunk, solved, strict=True):
                    if self.calls - used >= budget:
                        return out
                    self.calls += 1
                    if not res.success:
                        continue
                    st = self.complete(target, v, theta, res)
                    out.append(st)
                    if st.complete:
                        return out
        return out


def _nominal_poses(target: GraspTarget, variants: list[cand.Variant]) -> NDArray[np.float64]:
    """Grasp poses (len(variants), 4, 4; base frame) of the variants' nominal parameters,
    computed together for the variants of one family and flip."""
    out = np.empty((len(variants), 4, 4))
    groups: dict[tuple[str, bool], list[int]] = {}
    for i, v in enumerate(variants):
        groups.setdefault((v.family, v.flipped), []).append(i)
    for (family, flipped), idx in groups.items():
        thetas = np.array([variants[i].nominal for i in idx])
        out[idx] = cand.grasp_poses(target, family, thetas, flipped)
    return out


def _grid(v: cand.Variant) -> NDArray[np.float64]:
    """Parameter points (K, 4) of a variant other than the nominal one: those changing fewer
    parameters from the nominal first (tilt and yaw before height and offset), each point
    once, in the order of the product of tilts, yaws, heights and offsets otherwise."""
    lo, hi, nom = v.lower, v.upper, v.nominal
    tilts = [a for a in (nom[1], 0.5 * hi[1], 0.5 * lo[1], hi[1], lo[1]) if lo[1] <= a <= hi[1]]
    psis = [nom[0], lo[0], hi[0]]
    heights = [nom[3], hi[3], 0.5 * (lo[3] + hi[3]), lo[3]]
    offsets = [nom[2], lo[2], hi[2]]
    # each row once: the product of each parameter's distinct values (to 1e-9), in the order
    # of the product of tilts, yaws, heights and offsets
    a, p, h, s = (g.ravel() for g in np.meshgrid(*(_distinct(c) for c in (tilts, psis, heights,
                                                                            offsets)),
                                                  indexing="ij"))
    theta = np.column_stack([p, a, s, h])
    theta = theta[np.any(np.round(theta, 9) != np.round(nom, 9), axis=1)]
    changed = np.abs(theta - nom) > 1e-9
    order = np.lexsort((np.arange(len(theta)), changed.sum(axis=1),
                        changed[:, 2].astype(int) + changed[:, 3].astype(int)))
    return theta[order]


def _distinct(values) -> NDArray[np.float64]:
    """``values`` without the repeats (equal to 1e-9, the first kept), in order."""
    out, seen = [], set()
    for x in values:
        key = round(float(x), 9)
        if key not in seen:
            seen.add(key)
            out.append(float(x))
    return np.array(out)
