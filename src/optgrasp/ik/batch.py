"""Many IK targets at once: ``solve_ik_batch`` and ``fk_batch`` returning arrays.

The geometric solver runs its compiled search (one C call per target) through
CasADi's ``map`` over threads; the NLP runs its compiled iteration mapped over
every target still unsolved, start after start, in the order the single solve
uses, so each target gets the answer :func:`~optgrasp.ik.solve.solve_ik` gives it
(the geometric ``q`` bit for bit). Targets the fast paths leave open (the
geometric grid fall-back, NLP polishing backends, the QP) are solved one by one.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgrasp.errors import InvalidInput
from optgrasp.ik.cost import CostWeights
from optgrasp.ik.result import (
    ORIENTATION_TOLERANCE,
    POSITION_TOLERANCE,
    IKResult,
    IKStatus,
    check_target,
)
from optgrasp.ik.solve import (
    DEFAULT_SEARCH,
    METHODS,
    check_tolerances,
    get_solver,
    has_geometric,
    solve_ik,
)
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


def chunk_size(n: int, most: int = CHUNK) -> int:
    """Targets per mapped call for ``n`` open ones: the smallest power of 4 that holds them,
    at most ``most`` (fewer padded evaluations when few targets remain)."""
    c = 1
    while c < n and c < most:
        c *= 4
    return min(c, most)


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
        return np.array([s is IKStatus.SOLVED for s in self.status], dtype=bool)

    def __len__(self) -> int:
        return len(self.status)


def check_targets(targets: ArrayLike, name: str = "targets",
                  tol: float = 1e-6) -> NDArray[np.float64]:
    """``targets`` as a float array ``(N, 4, 4)`` of rigid transforms (see
    :func:`~optgrasp.ik.result.check_target`); the message names the first bad one."""
    try:
        arr = np.array(targets, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"{name} is not a numeric array of 4x4 poses") from exc
    if arr.ndim != 3 or arr.shape[1:] != (4, 4):
        raise InvalidInput(f"{name} must have shape (N, 4, 4), got shape {arr.shape}")
    R = arr[:, :3, :3]
    bad = ~np.isfinite(arr).all(axis=(1, 2))
    with np.errstate(invalid="ignore"):
        bad |= np.abs(arr[:, 3] - (0.0, 0.0, 0.0, 1.0)).max(axis=1) > tol
        bad |= np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3)).max(axis=(1, 2)) > tol
        bad |= np.linalg.det(R) <= 0.0
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        check_target(arr[i], f"{name}[{i}]", tol)      # raises with the reason
    return arr


def _check_seeds(robot, seeds, n: int) -> NDArray[np.float64] | None:
    if seeds is None:
        return None
    arr = np.array(seeds, dtype=float)
    if arr.shape == (robot.nq,):
        arr = np.broadcast_to(arr, (n, robot.nq)).copy()
    if arr.shape != (n, robot.nq):
        raise InvalidInput(f"seeds must have shape ({robot.nq},) or ({n}, {robot.nq}), got "
                           f"shape {arr.shape}")
    bad = ~np.isfinite(arr).all(axis=1)
    bad |= ((arr < robot.lower) | (arr > robot.upper)).any(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InvalidInput(f"seeds[{i}] must be finite and within the joint limits "
                           f"[{robot.lower.tolist()}, {robot.upper.tolist()}], got "
                           f"{arr[i].tolist()}")
    return arr


def fk_batch(robot, Q: ArrayLike) -> NDArray[np.float64]:
    """Tool poses ``(N, 4, 4)`` (base frame) of the configurations ``Q`` ``(N, nq)`` (rad),
    vectorised; NaN or inf in ``Q`` raise :class:`InvalidInput` naming the row."""
    try:
        Q = np.asarray(Q, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"configurations are not numeric: {Q!r}") from exc
    if Q.ndim != 2 or Q.shape[1] != robot.nq:
        raise InvalidInput(f"configurations must have shape (N, {robot.nq}), got {Q.shape}")
    bad = ~np.isfinite(Q).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InvalidInput(f"configurations[{i}] contains NaN or inf: {Q[i].tolist()}")
    return robot.fk_batch(Q)


def solve_ik_batch(robot, targets: ArrayLike, method: str = "auto",
                   seeds: ArrayLike | None = None, weights: CostWeights | None = None, *,
                   position_tolerance: float = POSITION_TOLERANCE,
                   orientation_tolerance: float = ORIENTATION_TOLERANCE,
                   threads: int | None = None, **options) -> IKBatchResult:
    """:func:`~optgrasp.ik.solve.solve_ik` for every pose of ``targets`` ``(N, 4, 4)``
    (base frame), as arrays.

    ``seeds`` is ``None``, one configuration ``(nq,)`` for all or ``(N, nq)`` (rad, within
    the limits); ``threads`` (default: the CPU count, at most 8) evaluate the compiled
    searches in parallel; ``options`` go to the solver as in ``solve_ik``. Bad input raises
    :class:`InvalidInput` naming the first bad target or seed.
    """
    t0 = time.perf_counter()
    if method not in METHODS:
        raise InvalidInput(f"unknown IK method {method!r}; choose one of {METHODS}")
    targets = check_targets(targets)
    n = targets.shape[0]
    seeds = _check_seeds(robot, seeds, n)
    if weights is not None and not isinstance(weights, CostWeights):
        raise InvalidInput(f"weights must be a CostWeights, got {type(weights).__name__}")
    threads = _threads(threads)
    tol = check_tolerances(position_tolerance, orientation_tolerance)
    out = _Answers(robot, n)
    geo_options = {"search": DEFAULT_SEARCH, **(options if method == "geometric" else {})}
    if method in ("geometric", "auto") and has_geometric(robot) and \
            geo_options["search"] == "golden":
        geo = get_solver(robot, "geometric", **tol, **geo_options)
        _geometric(geo, targets, seeds, weights, threads, out)
        if method == "auto":
            todo = np.flatnonzero(out.status_is(IKStatus.NO_CONVERGENCE))
            nlp = get_solver(robot, "nlp", **tol, **options)
            for i in todo:
                start = out.q[i] if seeds is None else seeds[i]
                res = nlp.solve(targets[i], start, weights, validate=False)
                if res.success:
                    out.put(i, res)
    elif method in ("nlp", "auto"):
        from optgrasp.ik.nlp_batch import solve_nlp_batch
        solve_nlp_batch(get_solver(robot, "nlp", **tol, **options), targets, seeds, weights,
                        threads, out)
    else:
        for i in range(n):
            out.put(i, solve_ik(robot, targets[i], method, None if seeds is None else seeds[i],
                                weights, **tol, **options))
    return out.result(time.perf_counter() - t0, method)


def _threads(threads: int | None) -> int:
    if threads is None:
        return max(1, min(os.cpu_count() or 1, 8))
    if int(threads) != threads or threads < 1:
        raise InvalidInput(f"threads must be an integer >= 1, got {threads!r}")
    return int(threads)


class _Answers:
    """The arrays of a batch being filled."""

    def __init__(self, robot, n: int) -> None:
        self.q = np.full((n, robot.nq), np.nan)
        self.status = np.empty(n, dtype=object)
        for i in range(n):          # np.full would turn the str-enum into a plain str
            self.status[i] = IKStatus.UNREACHABLE
        self.pe, self.oe, self.cost = np.full(n, math.inf), np.full(n, math.inf), \
            np.full(n, math.inf)
        self.detail = [""] * n

    def status_is(self, status: IKStatus) -> NDArray[np.bool_]:
        return np.array([s is status for s in self.status], dtype=bool)

    def put(self, i: int, res: IKResult) -> None:
        self.status[i], self.detail[i] = res.status, res.detail
        self.q[i] = np.nan if res.q is None else res.q
        self.pe[i], self.oe[i], self.cost[i] = (res.position_error, res.orientation_error,
                                                res.cost)

    def result(self, elapsed: float, method: str) -> IKBatchResult:
        return IKBatchResult(self.q, self.status, self.pe, self.oe, self.cost, elapsed, method,
                             tuple(self.detail))


def _geometric(geo, targets, seeds, weights, threads, out: _Answers) -> None:
    """Fill ``out`` with the geometric solver's answers (the compiled search mapped over
    the targets, the grid fall-back one by one where it finds nothing in limits)."""
    from optgrasp.ik import justina_search
    from optgrasp.ik.cost import DEFAULT_WEIGHTS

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
    pe, oe = pose_errors_batch(robot.fk_batch(Q[idx]), targets[idx])
    good = (pe <= geo.position_tolerance) & (oe <= geo.orientation_tolerance)
    out.q[idx] = Q[idx]
    out.pe[idx], out.oe[idx] = pe, oe
    out.cost[idx] = np.abs(Q[idx] - r) @ w
    for i, g in zip(idx, good, strict=True):
        out.status[i] = IKStatus.SOLVED if g else IKStatus.NO_CONVERGENCE
    for i in idx[~good]:
        out.detail[i] = geo.lost_precision
    for i in np.flatnonzero(~may | (length <= 0.0)):
        out.detail[i] = "wrist centre out of reach"
    for i in np.flatnonzero(may & (length > 0.0) & ~ok):
        out.put(i, geo.solve(targets[i], None if seeds is None else seeds[i], weights,
                             validate=False))
