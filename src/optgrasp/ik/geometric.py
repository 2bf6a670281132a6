"""Closed-form IK of Justina's 7-DOF arm by kinematic decoupling (thesis section 4.5).

Frames are the DH frames of ``optgrasp.dh.JUSTINA_ARM``. The wrist centre
(origin of DH frame 5) is the target position minus 0.165 m along the target's
approach axis. With the 0.065 m shoulder offset the upper arm starts at
``S1(q1) = 0.065 (cos q1, sin q1, 0)`` and points along
``(cos q1 cos q2, sin q1 cos q2, sin q2)``: the elbow always lies in the vertical
half-plane of azimuth ``q1`` about the shoulder (joint-1) axis. That azimuth,
i.e. ``q1`` itself, is the exact redundancy parameter (the elbow's swivel about
the shoulder axis): for each value, ``q4`` follows from |W - S1(q1)| (law of
cosines), ``q3`` and ``q2`` from the direction of W, two branches each, and
``q5, q6, q7`` are the Z-Y-Z angles of ``R04^T R_target`` (two branches). No
approximation of the offset is made: every candidate reproduces the target up
to rounding.

Two searches over ``q1``. ``search="golden"`` (what ``solve_ik`` and
``solve_ik_batch`` use) is one call of generated C
(:mod:`optgrasp.ik.justina_search`): a coarse grid over the exact set where the
wrist centre is in reach, all 8 branches per sample, then golden-section steps
on the most promising branches. The sampled search (``search="grid"``, the
class default, and the fall-back of the first when it finds no in-limit
branch) evaluates all 8 branches over a finer grid, refines around the lowest
local minima and, when nothing is in limits, keeps refining around the least
violation.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgrasp import dh
from optgrasp.errors import InvalidInput
from optgrasp.ik import justina_search
from optgrasp.ik.compiled import compiled
from optgrasp.ik.cost import DEFAULT_WEIGHTS, CostWeights
from optgrasp.ik.justina_branches import L1 as _L1
from optgrasp.ik.justina_branches import L2 as _L2
from optgrasp.ik.justina_branches import L3 as _L3
from optgrasp.ik.justina_branches import A as _A
from optgrasp.ik.justina_branches import all_branches_np, scored_branches_function
from optgrasp.ik.mapped import CHUNK, MappedCall
from optgrasp.ik.result import (
    ORIENTATION_TOLERANCE,
    POSITION_TOLERANCE,
    IKResult,
    IKStatus,
    SolverBase,
)
from optgrasp.profile import profile_of

_LO = np.asarray(dh.JUSTINA_ARM.lower)
_HI = np.asarray(dh.JUSTINA_ARM.upper)
_TWO_PI = 2.0 * math.pi
SEARCHES = ("golden", "grid")
#: cosine of the largest elbow angle in reach
C4_MIN = math.cos(max(abs(_LO[3]), abs(_HI[3])))
#: merit weight of a limit violation when ranking the branches to refine (1/rad)
GOLDEN_PENALTY = 2.0
#: limit violation (rad) accepted as rounding (acos near +-1 amplifies 1e-16 to 1e-8 at
#: stretched elbows); such solutions are clipped into the limits
_LIMIT_SLACK = 1e-7


def _check_table() -> None:
    """InvalidInput unless ``dh.JUSTINA_ARM`` has the structure the closed form assumes."""
    expected = [(0.0, _A, 1, 0.0), (0.0, 0.0, 1, 1), (_L1, 0.0, -1, -1), (0.0, 0.0, 1, 0.0),
                (_L2, 0.0, -1, 0.0), (0.0, 0.0, 1, 0.0), (_L3, 0.0, 0, 0.0)]
    for row, (d, a, alpha, off) in zip(dh.JUSTINA_ARM.rows, expected, strict=True):
        if not (row.d == d and row.a == a and math.isclose(row.alpha, alpha * math.pi / 2)
                and math.isclose(row.offset, off * math.pi / 2, abs_tol=0.0)):
            raise InvalidInput(f"the geometric solver assumes Justina's DH structure, got {row}")


def reach_intervals(wrist: NDArray[np.float64]) -> list[tuple[float, float]]:
    """Intervals of ``q1`` (rad, within its limits) where the wrist centre ``wrist`` (DH frame
    0, m) is at a distance from S1(q1) that an in-limit elbow angle can produce."""
    wx, wy, wz = (float(v) for v in wrist)
    c4_min = math.cos(max(abs(_LO[3]), abs(_HI[3])))
    d2_min = _L1 * _L1 + _L2 * _L2 + 2 * _L1 * _L2 * c4_min
    d2_max = (_L1 + _L2) ** 2
    w2 = wx * wx + wy * wy + wz * wz + _A * _A
    rho = math.hypot(wx, wy)
    lo1, hi1 = float(_LO[0]), float(_HI[0])
    if rho * _A < 1e-15:
        return [(lo1, hi1)] if d2_min <= w2 <= d2_max else []
    # d^2(q1) = w2 - 2 a rho cos(q1 - phi) must lie in [d2_min, d2_max]
    cmin = (w2 - d2_max) / (2 * _A * rho)
    cmax = (w2 - d2_min) / (2 * _A * rho)
    if cmin > 1.0 or cmax < -1.0:
        return []
    u_lo = math.acos(min(1.0, cmax))          # |q1 - phi| in [u_lo, u_hi]
    u_hi = math.acos(max(-1.0, cmin))
    phi = math.atan2(wy, wx)
    out = []
    for k in (-1, 0, 1):
        for lo, hi in ((phi + u_lo, phi + u_hi), (phi - u_hi, phi - u_lo)):
            lo, hi = max(lo + k * _TWO_PI, lo1), min(hi + k * _TWO_PI, hi1)
            if lo <= hi:
                out.append((lo, hi))
    out.sort()
    merged: list[tuple[float, float]] = []
    for lo, hi in out:
        if merged and lo <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(hi, merged[-1][1]))
        else:
            merged.append((lo, hi))
    return merged


class GeometricIK(SolverBase):
    """Closed-form IK for Justina's arm (right or left), searched over ``q1``.

    ``n_samples`` values of ``q1`` are spread over the interval where the wrist
    centre is in reach and all 8 branches evaluated at once; then ``n_refine``
    samples around each of the ``windows`` lowest local minima of the per-sample
    score go in one more batch, and ``refine_levels`` times ``n_refine`` around
    the best one. With ``compile`` the branches are evaluated by generated C
    (CasADi, cached on disk like the NLP), otherwise by numpy.
    When no sample has an in-limit branch, up to ``rescue_levels`` refinements
    around the least limit violation look for one. These settings are those of the
    default ``search="grid"``; ``search="golden"`` runs
    :func:`~optgrasp.ik.justina_search.search_function` with ``coarse`` grid samples,
    ``top`` refined branches and ``golden`` golden-section steps each (generated C with
    ``compile``, CasADi's virtual machine without), and the grid search only when that
    finds no in-limit branch. Targets are 4x4 tool poses in the robot's base frame.
    """

    method = "geometric"

    lost_precision = "closed form lost precision"

    def __init__(self, robot, n_samples: int = 96, n_refine: int = 16, windows: int = 4,
                 refine_levels: int = 0,
                 rescue_levels: int = 40, compile: bool = True, search: str = "grid",
                 coarse: int = 32, top: int = 4, golden: int = 12,
                 position_tolerance: float = POSITION_TOLERANCE,
                 orientation_tolerance: float = ORIENTATION_TOLERANCE) -> None:
        if not profile_of(robot).closed_form_ik:
            raise InvalidInput(f"the geometric solver needs Justina's arm, got {robot!r}")
        _check_table()
        for name, v in (("n_samples", n_samples), ("n_refine", n_refine)):
            if int(v) != v or v < 3:
                raise InvalidInput(f"{name} must be an integer >= 3, got {v!r}")
        for name, v in (("refine_levels", refine_levels), ("rescue_levels", rescue_levels),
                        ("windows", windows), ("golden", golden)):
            if int(v) != v or v < 0:
                raise InvalidInput(f"{name} must be an integer >= 0, got {v!r}")
        if search not in SEARCHES:
            raise InvalidInput(f"unknown search {search!r}; choose one of {SEARCHES}")
        if int(coarse) != coarse or coarse < 3:
            raise InvalidInput(f"coarse must be an integer >= 3, got {coarse!r}")
        if int(top) != top or not 1 <= top <= 8:
            raise InvalidInput(f"top must be an integer in [1, 8], got {top!r}")
        self.robot = robot
        self.n_samples, self.n_refine = int(n_samples), int(n_refine)
        self.refine_levels, self.rescue_levels = int(refine_levels), int(rescue_levels)
        self.windows = int(windows)
        self.position_tolerance = position_tolerance
        self.orientation_tolerance = orientation_tolerance
        self._base_inv = np.linalg.inv(robot.dh_base_pose)
        self._mirror = robot.arm == "left"
        self._lo = np.asarray(robot.lower, dtype=float)
        self._hi = np.asarray(robot.upper, dtype=float)
        self._compiled = None
        if compile:
            self._setup_compiled()
        self.search = search
        self._golden = (int(coarse), int(top), int(golden), GOLDEN_PENALTY)
        self._weights: dict = {}
        self._maps: dict = {}
        if search == "golden":
            self._setup_golden(compile)
        self.settings = {"n_samples": self.n_samples, "n_refine": self.n_refine,
                         "compiled": bool(compile),
                         "windows": self.windows,
                         "refine_levels": self.refine_levels,
                         "rescue_levels": self.rescue_levels, "search": search,
                         "coarse": int(coarse), "top": int(top), "golden": int(golden)}

    def _setup_golden(self, compile: bool) -> None:
        fn = justina_search.search_function(*self._golden)
        self._search_fn = compiled(fn) if compile else fn
        self._g_in = [np.zeros(12), self._lo.copy(), self._hi.copy(), np.zeros(7), np.zeros(7),
                      np.zeros(7), np.zeros(1), np.array([C4_MIN])]
        self._g_out = [np.zeros(7), np.zeros(1), np.zeros(1), np.zeros(1)]
        self._g_buf, self._g_eval = self._search_fn.buffer()
        for i, arr in enumerate(self._g_in):
            self._g_buf.set_arg(i, memoryview(arr))
        for i, arr in enumerate(self._g_out):
            self._g_buf.set_res(i, memoryview(arr))
        # the search's T input (DH frame 0, column-major 3 x 4) seen as a 3 x 4 array, and
        # the rows of the base-to-DH-frame-0 transform that give it from a target
        self._g_T = self._g_in[0].reshape(4, 3).T
        # mirror_pose(B T) = M B T M: the rows of M B, then column 1 negated
        to_dh0 = dh.MIRROR_Y @ self._base_inv if self._mirror else self._base_inv
        self._g_rows = np.ascontiguousarray(to_dh0[:3])
        self._g_wr: tuple | None = None

    def search_inputs(self, weights: CostWeights | None = None):
        """(w, r): per-joint weights and reference posture of ``weights``, cached."""
        if weights is None or weights is DEFAULT_WEIGHTS:
            wr = self._weights.get(None)
            if wr is None:
                wr = self._weights[None] = (DEFAULT_WEIGHTS.joint_weights(7),
                                            DEFAULT_WEIGHTS.reference_posture(7))
            return wr
        wr = self._weights.get(weights)
        if wr is None:
            if len(self._weights) > 64:
                self._weights.clear()
            wr = self._weights[weights] = (weights.joint_weights(7),
                                           weights.reference_posture(7))
        return wr

    def _setup_compiled(self) -> None:
        m = self._batch = max(self.n_samples + 4, self.windows * self.n_refine, self.n_refine)
        self._compiled = compiled(scored_branches_function(m))
        self._T_in, self._q1_in = np.zeros(12), np.zeros(m)
        self._lo_in, self._hi_in = self._lo.copy(), self._hi.copy()
        self._w_in, self._r_in = np.zeros(7), np.zeros(7)
        self._Q_out, self._v_out, self._c_out = np.zeros(56 * m), np.zeros(8 * m), np.zeros(8 * m)
        # zero-copy evaluation on these preallocated arrays
        self._buf, self._eval = self._compiled.buffer()
        for i, arr in enumerate((self._T_in, self._q1_in, self._lo_in, self._hi_in, self._w_in,
                                 self._r_in)):
            self._buf.set_arg(i, memoryview(arr))
        for i, arr in enumerate((self._Q_out, self._v_out, self._c_out)):
            self._buf.set_res(i, memoryview(arr))

    def to_dh(self, target: NDArray[np.float64]) -> NDArray[np.float64]:
        """Target in the base frame -> tool pose in the right arm's DH frame 0."""
        T = self._base_inv @ target
        return dh.mirror_pose(T) if self._mirror else T

    def to_dh_batch(self, targets: NDArray[np.float64]) -> NDArray[np.float64]:
        """:meth:`to_dh` of a stack of targets ``(N, 4, 4)``."""
        T = self._base_inv @ targets
        return dh.mirror_pose(T) if self._mirror else T

    def may_reach_batch(self, T_dh: NDArray[np.float64]) -> NDArray[np.bool_]:
        """``(N,)``: the cheap necessary reach test of :meth:`solve` on targets in DH frame 0."""
        W = T_dh[:, :3, 3] - _L3 * T_dh[:, :3, 2]
        w2 = (W * W).sum(axis=1) + _A * _A
        reach = 2.0 * _A * np.hypot(W[:, 0], W[:, 1]) + 1e-9
        return (w2 - reach <= _D2_MAX) & (w2 + reach >= _D2_MIN)

    def search_batch(self, T_dh, w, r, seeds, sw, threads: int = 1, with_cost: bool = False):
        """The compiled search (``search="golden"`` only) on targets ``T_dh`` ``(N, 4, 4)``
        in DH frame 0, with seeds ``(7, N)`` and the seed weight ``sw`` (one, or ``(N,)``:
        one per target): ``q (N, 7)``, ``score (N,)``, ``length (N,)`` as
        :func:`~optgrasp.ik.justina_search.search_function` defines them (``with_cost``:
        and its thesis ``cost (N,)``). Mapped calls of at most
        :data:`~optgrasp.ik.mapped.CHUNK` targets, each of exactly the targets it has (no
        padding: a call costs little more than its targets)."""
        if self.search != "golden":
            raise InvalidInput("search_batch needs the golden search")
        n = T_dh.shape[0]
        th = threads if self.settings["compiled"] else 1
        sw = np.asarray(sw, float)
        Q, score, length, cost = np.empty((n, 7)), np.empty(n), np.empty(n), np.empty(n)
        for s in range(0, n, CHUNK):
            e = min(n, s + CHUNK)
            call = self._search_call(e - s, th, w, r)
            ins = call.inputs
            ins[0][:] = np.swapaxes(T_dh[s:e, :3, :4], 1, 2).reshape(e - s, 12)
            ins[5][:] = seeds[:, s:e].T
            ins[6][:, 0] = sw if sw.ndim == 0 else sw[s:e]
            q, sc, ln, c = call()
            Q[s:e], score[s:e], length[s:e], cost[s:e] = q, sc[:, 0], ln[:, 0], c[:, 0]
        return (Q, score, length, cost) if with_cost else (Q, score, length)

    def _search_call(self, n: int, threads: int, w, r) -> MappedCall:
        """The mapped search of ``n`` targets, its limits and elbow bound written once and
        the weights ``w``, ``r`` (7,) now; the caller fills the targets, the seeds and the
        seed weights."""
        call = self._maps.get((n, threads))
        if call is None:
            call = self._maps[n, threads] = MappedCall(self._search_fn, n, threads)
            call.inputs[1][:], call.inputs[2][:], call.inputs[7][:] = self._lo, self._hi, C4_MIN
        call.inputs[3][:], call.inputs[4][:] = w, r
        return call

    def is_reachable(self, target: NDArray[np.float64]) -> bool:
        """Exact test that the wrist centre of ``target`` (base frame) is within reach of an
        in-limit ``q1`` and elbow angle (necessary for a solution, not sufficient)."""
        T = self.to_dh(target)
        return bool(reach_intervals(T[:3, 3] - _L3 * T[:3, 2]))

    def _branches(self, T_dh, q1, w, r):
        """(Q (8, N, 7), limit violation (8, N), cost (8, N)) for the samples ``q1``."""
        if self._compiled is None:
            Q, ok = all_branches_np(T_dh, q1)
            viol = (np.maximum(self._lo - Q, 0.0) + np.maximum(Q - self._hi, 0.0)).sum(axis=-1)
            viol[~ok] = np.inf
            return Q, viol, np.abs(Q - r) @ w
        n, m = q1.size, self._batch
        if n > m:
            parts = [self._branches(T_dh, q1[i:i + m], w, r) for i in range(0, n, m)]
            return tuple(np.concatenate(x, axis=1) for x in zip(*parts, strict=True))
        self._T_in[:] = T_dh[:3, :4].ravel(order="F")
        self._q1_in[:n] = q1
        self._q1_in[n:] = q1[-1]
        self._w_in[:], self._r_in[:] = w, r
        self._eval()
        Q = self._Q_out.reshape(m, 8, 7)[:n].transpose(1, 0, 2).copy()
        viol = self._v_out.reshape(m, 8)[:n].T.copy()
        cost = self._c_out.reshape(m, 8)[:n].T.copy()
        return Q, viol, cost

    def _evaluate(self, T_dh, q1, w, r, seed, seed_w):
        """Best branch over the samples ``q1``: (feasible?, q, cost or violation, sample index,
        per-sample score: the best cost, or 1e3 + the least violation when none is in limits)."""
        Q, viol, cost = self._branches(T_dh, q1, w, r)
        if seed_w > 0.0:
            d = Q - seed
            cost += seed_w * np.einsum("...i,...i->...", d, d)
        feasible = viol <= _LIMIT_SLACK
        score = np.where(feasible, cost, 1e3 + viol)
        b = np.argmin(score, axis=0)
        per_sample = score[b, np.arange(q1.size)]
        k = int(np.argmin(per_sample))
        found = bool(feasible[b[k], k])
        return found, Q[b[k], k], (cost if found else viol)[b[k], k], k, per_sample

    def solve(self, target: ArrayLike, seed: ArrayLike | None = None,
              weights: CostWeights | None = None, *, validate: bool = True) -> IKResult:
        """Lowest-cost in-limit solution for ``target`` (4x4 tool pose, base frame).

        ``seed`` (rad) only enters through ``weights.seed_weight``. With
        ``validate=False`` the caller guarantees ``target`` is a float64 4x4 rigid
        transform (e.g. from :func:`~optgrasp.ik.result.check_target`), ``seed`` a finite
        float array of shape ``(7,)`` or ``None`` and ``weights`` a
        :class:`CostWeights` or ``None``; nothing is checked then.
        """
        t0 = time.perf_counter()
        if validate:
            target, seed, weights = self._inputs(target, seed, weights, validate)
        weights = weights or DEFAULT_WEIGHTS
        w, r = self.search_inputs(weights)
        seed_w = weights.seed_weight if seed is not None else 0.0
        if self.search == "golden":
            return self._golden_solve(target, seed, seed_w, weights, w, r, t0)
        T_dh = self.to_dh(target)
        if not _may_reach(T_dh):
            return self._result(IKStatus.UNREACHABLE, None, target, weights, 0, t0,
                                "wrist centre out of reach")
        return self._grid(target, T_dh, seed, seed_w, weights, w, r, t0)

    def _golden_solve(self, target, seed, seed_w, weights, w, r, t0) -> IKResult:
        """The compiled search of ``target`` (base frame), the grid search where it finds no
        in-limit branch."""
        g = self._g_in
        np.matmul(self._g_rows, target, out=self._g_T)
        if self._mirror:
            self._g_T[:, 1] *= -1.0
        wr = self._g_wr             # the cached arrays of the weights last copied in
        if wr is None or wr[0] is not w or wr[1] is not r:
            g[3][:], g[4][:] = w, r
            self._g_wr = (w, r)
        if seed_w > 0.0 or g[6][0] != 0.0:
            g[6][0] = seed_w
            g[5][:] = 0.0 if seed is None else seed
        self._g_eval()
        q, score, length, cost = self._g_out
        if score[0] < justina_search.INFEASIBLE:
            return self._result(IKStatus.SOLVED, q.copy(), target, weights, 1, t0, "",
                                float(cost[0]))
        if length[0] <= 0.0:
            return self._result(IKStatus.UNREACHABLE, None, target, weights, 0, t0,
                                "wrist centre out of reach")
        return self._grid(target, self.to_dh(target), seed, seed_w, weights, w, r, t0)

    def _grid(self, target, T_dh, seed, seed_w, weights, w, r, t0) -> IKResult:
        """The sampled search (``search="grid"``) of ``target`` (``T_dh`` in DH frame 0)."""
        intervals = reach_intervals(T_dh[:3, 3] - _L3 * T_dh[:3, 2])
        if not intervals:
            return self._result(IKStatus.UNREACHABLE, None, target, weights, 0, t0,
                                "wrist centre out of reach")
        q1 = _spread(intervals, self.n_samples)
        found, best_q, best, k, per_sample = self._evaluate(T_dh, q1, w, r, seed, seed_w)
        evals = 1
        centre = q1[k]
        step = float(np.diff(q1).max()) if q1.size > 1 else 0.0
        if self.windows > 0 and q1.size > 2:
            # one batch around the lowest local minima of the per-sample score: narrow
            # in-limit intervals and cheaper valleys that the coarse grid straddles
            inner = (per_sample[1:-1] <= per_sample[:-2]) & (per_sample[1:-1] <= per_sample[2:])
            minima = np.flatnonzero(inner) + 1
            minima = minima[np.argsort(per_sample[minima])[: self.windows]]
            if minima.size:
                q1w = np.concatenate([np.linspace(q1[i - 1], q1[i + 1], self.n_refine)
                                      for i in minima])
                ok, q, score, kw, _ = self._evaluate(T_dh, q1w, w, r, seed, seed_w)
                evals += 1
                if (ok and not found) or (ok == found and score < best):
                    found, best_q, best, centre = ok, q, score, q1w[kw]
                    step = 2.0 * step / (self.n_refine - 1)
        found, best_q, best, evals = self._refine(T_dh, w, r, seed, seed_w, found, best_q, best,
                                                  centre, step, evals)
        if not found:
            return self._result(IKStatus.NO_CONVERGENCE, np.clip(best_q, self._lo, self._hi),
                                target, weights, evals, t0,
                                f"no in-limit branch found (least limit violation {best:.3g} rad)")
        return self._result(IKStatus.SOLVED, np.clip(best_q, self._lo, self._hi), target,
                            weights, evals, t0, "")

    def _refine(self, T_dh, w, r, seed, seed_w, found, best_q, best, centre, step, evals):
        """``refine_levels`` (or, with nothing in limits yet, up to ``rescue_levels``) grids
        of ``n_refine`` samples shrinking around the best one."""
        levels = self.refine_levels if found else self.rescue_levels
        stalled = 0
        while levels > 0 and step > 1e-9:
            levels -= 1
            lo, hi = max(centre - step, self._lo[0]), min(centre + step, self._hi[0])
            q1r = np.linspace(lo, hi, self.n_refine)
            ok, q, score, k, _ = self._evaluate(T_dh, q1r, w, r, seed, seed_w)
            evals += 1
            if not (ok or found):
                stalled = stalled + 1 if score > 0.9 * best else 0
                if stalled > 2:     # the least violation stopped shrinking: no solution here
                    break
            if (ok and not found) or (ok == found and score < best):
                if ok and not found:
                    found = True
                    levels = self.refine_levels
                best_q, best, centre = q, score, q1r[k]
            step = 2.0 * (hi - lo) / (self.n_refine - 1)
        return found, best_q, best, evals


def _may_reach(T_dh: NDArray[np.float64]) -> bool:
    """False when the wrist centre of ``T_dh`` is out of reach whatever ``q1`` (a cheap
    necessary test: the distance from S1(q1) ranges over |W|^2 + a^2 -+ 2 a rho)."""
    wx, wy, wz = (float(T_dh[i, 3] - _L3 * T_dh[i, 2]) for i in range(3))
    w2 = wx * wx + wy * wy + wz * wz + _A * _A
    reach = 2.0 * _A * math.hypot(wx, wy) + 1e-9
    return w2 - reach <= _D2_MAX and w2 + reach >= _D2_MIN


_D2_MIN = _L1 * _L1 + _L2 * _L2 + 2 * _L1 * _L2 * C4_MIN
_D2_MAX = (_L1 + _L2) ** 2


def _spread(intervals: list[tuple[float, float]], n: int) -> NDArray[np.float64]:
    """``n`` samples over the union of ``intervals``, proportional to length, ends included."""
    if len(intervals) == 1:
        return np.linspace(intervals[0][0], intervals[0][1], n)
    lengths = np.array([hi - lo for lo, hi in intervals])
    total = lengths.sum()
    if total <= 0.0:
        return np.array([lo for lo, _ in intervals])
    counts = np.maximum(2, np.round(n * lengths / total).astype(int))
    return np.concatenate([np.linspace(lo, hi, c)
                           for (lo, hi), c in zip(intervals, counts, strict=True)])
