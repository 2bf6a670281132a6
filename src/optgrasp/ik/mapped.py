"""Compiled IK functions mapped over many targets, and the arrays of a batch's answers.

Shared by the batch entry point (:mod:`optgrasp.ik.batch`), the NLP's batch
(:mod:`optgrasp.ik.nlp_batch`) and the geometric solver's batched search.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from optgrasp.ik import justina_search
from optgrasp.ik.compiled import compiled
from optgrasp.ik.cost import DEFAULT_WEIGHTS
from optgrasp.ik.result import IKResult, IKStatus
from optgrasp.ik.symbolic import fk_function
from optgrasp.poses import pose_errors_batch

#: most targets per mapped call
CHUNK = 256


class MappedCall:
    """``fn`` mapped over ``n`` targets, evaluated on preallocated arrays (no copies into
    CasADi matrices): ``inputs[i]`` and ``outputs[i]`` are ``(n, size)`` C-ordered arrays,
    row ``k`` target ``k``'s column-major value. Parallel over ``threads`` when ``n`` is
    at least :data:`PARALLEL_FROM`."""

    def __init__(self, fn, n: int, threads: int) -> None:
        par = threads > 1 and n >= PARALLEL_FROM
        self.fn = fn.map(n, "thread" if par else "serial", threads if par else 1)
        self.inputs = [np.zeros((n, fn.nnz_in(i))) for i in range(fn.n_in())]
        self.outputs = [np.zeros((n, fn.nnz_out(i))) for i in range(fn.n_out())]
        self._buf, self._eval = self.fn.buffer()
        for i, arr in enumerate(self.inputs):
            self._buf.set_arg(i, memoryview(arr))
        for i, arr in enumerate(self.outputs):
            self._buf.set_res(i, memoryview(arr))

    def __call__(self) -> list[NDArray[np.float64]]:
        self._eval()
        return self.outputs


#: smallest mapped call worth threads
PARALLEL_FROM = 64


def map_rows(fn, calls: dict, inputs, chunk: int = 16, threads: int = 1
             ) -> list[NDArray[np.float64]]:
    """``fn`` on every row of ``inputs`` (one ``(n, fn.nnz_in(i))`` array, or anything that
    broadcasts to it, per input): its outputs ``(n, fn.nnz_out(i))``. Mapped calls of at
    most ``chunk`` rows (on ``threads`` from :data:`PARALLEL_FROM` rows); ``calls`` keeps
    the mapped call of each block size and thread count."""
    n = len(inputs[0])
    outs = [np.empty((n, fn.nnz_out(i))) for i in range(fn.n_out())]
    for s in range(0, n, chunk):
        e = min(n, s + chunk)
        call = calls.get((e - s, threads))
        if call is None:
            call = calls[e - s, threads] = MappedCall(fn, e - s, threads)
        for arr, x in zip(call.inputs, inputs, strict=True):
            arr[:] = x[s:e] if np.ndim(x) == 2 else x
        for out, res in zip(outs, call(), strict=True):
            out[s:e] = res
    return outs


def chunk_size(n: int, most: int = CHUNK) -> int:
    """Targets per mapped call for ``n`` open ones: the smallest power of 4 that holds them,
    at most ``most`` (fewer padded evaluations when few targets remain)."""
    c = 1
    while c < n and c < most:
        c *= 4
    return min(c, most)


_FK: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def fk_rows(robot, Q: NDArray[np.float64], threads: int = 1) -> NDArray[np.float64]:
    """Tool poses ``(N, 4, 4)`` (base frame) of the in-range configurations ``Q`` ``(N, nq)``
    by the chain's forward kinematics compiled to C, mapped over the rows."""
    entry = _FK.get(robot)
    if entry is None:
        entry = _FK[robot] = (compiled(fk_function(robot.chain, "chain_fk"), tag="fk"), {})
    fn, calls = entry
    out = map_rows(fn, calls, [Q], CHUNK, threads)[0]
    return out.reshape(-1, 4, 4).transpose(0, 2, 1)      # CasADi's 4 x 4 is column-major


@dataclass(frozen=True)
class IKBatchResult:
    """Answers for ``N`` targets, as arrays.

    ``q`` ``(N, nq)`` rad (NaN rows where there is no configuration), ``success``
    ``(N,)``, ``status`` ``(N,)`` of :class:`IKStatus`, ``position_error`` (m) and
    ``orientation_error`` (rad) ``(N,)`` measured by FK of ``q`` against the target
    (``inf`` without ``q``), ``cost`` the thesis cost of ``q`` (``inf`` without),
    ``time_s`` the wall time of the whole batch, ``detail`` the reason per target.
    """

    q: NDArray[np.float64]
    status: NDArray[np.object_]
    position_error: NDArray[np.float64]
    orientation_error: NDArray[np.float64]
    cost: NDArray[np.float64]
    time_s: float
    method: str
    detail: tuple[str, ...] = field(default=(), repr=False)

    @property
    def success(self) -> NDArray[np.bool_]:
        """``(N,)``: True where the status is ``solved``."""
        return np.asarray(self.status == IKStatus.SOLVED, dtype=bool)

    def __len__(self) -> int:
        return len(self.status)


class BatchAnswers:
    """The arrays of a batch being filled."""

    def __init__(self, robot, n: int) -> None:
        self.q = np.full((n, robot.nq), np.nan)
        self.status = np.empty(n, dtype=object)
        self.status[:] = IKStatus.UNREACHABLE       # np.full would make it a plain str
        self.pe, self.oe, self.cost = np.full(n, math.inf), np.full(n, math.inf), \
            np.full(n, math.inf)
        self.detail = [""] * n

    def status_is(self, status: IKStatus) -> NDArray[np.bool_]:
        return np.asarray(self.status == status, dtype=bool)

    def put(self, i: int, res: IKResult) -> None:
        self.status[i], self.detail[i] = res.status, res.detail
        self.q[i] = np.nan if res.q is None else res.q
        self.pe[i], self.oe[i], self.cost[i] = (res.position_error, res.orientation_error,
                                                res.cost)

    def result(self, elapsed: float, method: str) -> IKBatchResult:
        return IKBatchResult(self.q, self.status, self.pe, self.oe, self.cost, elapsed, method,
                             tuple(self.detail))


def geometric_batch(geo, targets, seeds, weights, threads, out: BatchAnswers) -> None:
    """Fill ``out`` with the geometric solver's answers (the compiled search mapped over
    the targets, the grid fall-back one by one where it finds nothing in limits)."""
    weights = weights or DEFAULT_WEIGHTS
    robot = geo.robot
    T_dh = geo.to_dh_batch(targets)
    n = targets.shape[0]
    w, r = geo.search_inputs(weights)
    sw = weights.seed_weight if seeds is not None else 0.0
    seed_cols = np.zeros((7, n)) if seeds is None else seeds.T
    may = geo.may_reach_batch(T_dh)
    Q, score, length = geo.search_batch(T_dh, w, r, seed_cols, sw, threads)
    ok = may & (length > 0.0) & (score < justina_search.INFEASIBLE)
    Q = np.clip(Q, geo._lo, geo._hi)
    idx = np.flatnonzero(ok)
    pe, oe = pose_errors_batch(fk_rows(robot, Q[idx]), targets[idx])
    good = (pe <= geo.position_tolerance) & (oe <= geo.orientation_tolerance)
    out.q[idx] = Q[idx]
    out.pe[idx], out.oe[idx] = pe, oe
    out.cost[idx] = np.abs(Q[idx] - r) @ w
    out.status[idx[good]] = IKStatus.SOLVED
    out.status[idx[~good]] = IKStatus.NO_CONVERGENCE
    for i in idx[~good]:
        out.detail[i] = geo.lost_precision
    for i in np.flatnonzero(~may | (length <= 0.0)):
        out.detail[i] = "wrist centre out of reach"
    for i in np.flatnonzero(may & (length > 0.0) & ~ok):
        out.put(i, geo.solve(targets[i], None if seeds is None else seeds[i], weights,
                             validate=False))
