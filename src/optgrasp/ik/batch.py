"""Many IK targets at once: ``solve_ik_batch`` and ``fk_batch`` returning arrays.

The geometric solver runs its compiled search (one C call per target) through
CasADi's ``map`` over threads; the NLP runs its compiled iteration mapped over
every target still unsolved, start after start, in the order the single solve
uses, so each target gets the answer :func:`~optgrasp.ik.solve.solve_ik` gives it
(the geometric ``q`` bit for bit). Targets the fast paths leave open (the
geometric grid fall-back, NLP polishing backends, the QP) are solved one by one.
"""

from __future__ import annotations

import os
import time

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgrasp.errors import InvalidInput
from optgrasp.ik.cost import CostWeights
from optgrasp.ik.mapped import BatchAnswers, IKBatchResult, geometric_batch
from optgrasp.ik.nlp_batch import solve_nlp_batch
from optgrasp.ik.result import (
    ORIENTATION_TOLERANCE,
    POSITION_TOLERANCE,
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
    out = BatchAnswers(robot, n)
    geo_options = {"search": DEFAULT_SEARCH, **(options if method == "geometric" else {})}
    if method in ("geometric", "auto") and has_geometric(robot) and \
            geo_options["search"] == "golden":
        geo = get_solver(robot, "geometric", **tol, **geo_options)
        geometric_batch(geo, targets, seeds, weights, threads, out)
        if method == "auto":
            todo = np.flatnonzero(out.status_is(IKStatus.NO_CONVERGENCE))
            nlp = get_solver(robot, "nlp", **tol, **options)
            for i in todo:
                start = out.q[i] if seeds is None else seeds[i]
                res = nlp.solve(targets[i], start, weights, validate=False)
                if res.success:
                    out.put(i, res)
    elif method in ("nlp", "auto"):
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
