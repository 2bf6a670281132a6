"""The NLP solver over many targets: its compiled iteration mapped over every open target.

Start after start (Justina's closed form, the seed, mid-limits, the fixed
pseudo-random ones, as :meth:`NlpIK.solve` orders them), every target not yet
solved runs up to ``max_calls`` mapped calls, leaving when it meets the pose or
stalls, with the single solve's rules; solved ones get the same polishing.
"""

from __future__ import annotations

import math

import numpy as np

from optgrasp.ik.cost import DEFAULT_WEIGHTS
from optgrasp.ik.mapped import (
    CHUNK,
    BatchAnswers,
    MappedCall,
    chunk_size,
    fk_rows,
    geometric_batch,
)
from optgrasp.ik.result import IKStatus
from optgrasp.poses import pose_errors_batch


def solve_nlp_batch(nlp, targets, seeds, weights, threads: int, out) -> None:
    """Fill ``out`` (the batch's arrays) with ``nlp``'s answers for ``targets`` ``(N, 4, 4)``."""

    weights = weights or DEFAULT_WEIGHTS
    n, nq = targets.shape[0], nlp.n
    w, r = weights.joint_weights(nq), weights.reference_posture(nq)
    beta = weights.seed_weight if seeds is not None else 0.0
    P = _params(targets, w, r, seeds, beta)
    reach = np.array([nlp.reach.contains(T[:3, 3]) for T in targets], dtype=bool)
    if nlp.workspace is not None:
        reach &= np.array([nlp.workspace.is_reachable(T[:3, 3]) for T in targets], dtype=bool)
    for i in np.flatnonzero(~reach):
        out.detail[i] = "target position outside the reach sphere" if not \
            nlp.reach.contains(targets[i][:3, 3]) else "target position outside the workspace map"
    starts = []                               # (q (N, nq), known feasible (N,))
    active = reach.copy()
    if nlp._geometric is not None:
        geo = BatchAnswers(nlp.robot, n)
        geometric_batch(nlp._geometric, targets, seeds, weights, threads, geo)
        lost = geo.status_is(IKStatus.UNREACHABLE)
        for i in np.flatnonzero(active & lost):
            out.detail[i] = "wrist centre out of reach"
        active &= ~lost
        starts.append((geo.q, geo.status_is(IKStatus.SOLVED)))
    no = np.zeros(n, dtype=bool)
    if seeds is not None:
        starts.append((seeds, no))
    starts.append((np.broadcast_to(0.5 * (nlp.lo + nlp.hi), (n, nq)), no))
    starts += [(np.broadcast_to(q, (n, nq)), no) for q in nlp._starts[: nlp.restarts]]
    step = _Stepper(nlp, P, threads, CHUNK)
    best_q, best_e = np.full((n, nq), np.nan), np.full(n, math.inf)
    solved = np.zeros(n, dtype=bool)
    Q_final = np.full((n, nq), np.nan)
    for Q0, known in starts:
        open_ = np.flatnonzero(active & ~solved)
        if open_.size == 0:
            break
        Q = np.clip(Q0[open_], nlp.lo, nlp.hi)
        feasible = known[open_].copy()
        run = ~feasible
        prev = np.full(open_.size, math.inf)
        E = np.zeros((open_.size, 12))
        for _ in range(nlp.max_calls):
            idx = np.flatnonzero(run)
            if idx.size == 0:
                break
            Q[idx], E[idx] = step(Q[idx], open_[idx])
            met = _met(nlp, E[idx])
            feasible[idx[met]] = True
            e_norm = np.einsum("ij,ij->i", E[idx], E[idx])
            stall = ~met & (e_norm > 0.25 * prev[idx])
            prev[idx] = e_norm
            run[idx[met | stall]] = False
        tried = ~known[open_]
        e_norm = np.einsum("ij,ij->i", E, E)
        better = tried & (e_norm < best_e[open_])
        best_q[open_[better]], best_e[open_[better]] = Q[better], e_norm[better]
        done = np.flatnonzero(feasible)
        if done.size:
            Q_final[open_[done]] = _polish(nlp, step, Q[done], open_[done], w, r, seeds, beta,
                                           targets, P)
            solved[open_[done]] = True
    _fill(nlp, out, targets, weights, solved, Q_final, best_q, active, 1 + nlp.restarts)


def _params(targets, w, r, seeds, beta):
    n, nq = targets.shape[0], w.size
    P = np.zeros((n, 12 + 3 * nq + 1))
    P[:, :9] = np.swapaxes(targets[:, :3, :3], 1, 2).reshape(n, 9)
    P[:, 9:12] = targets[:, :3, 3]
    P[:, 12:12 + nq], P[:, 12 + nq:12 + 2 * nq] = w, r
    if seeds is not None:
        P[:, 12 + 2 * nq:12 + 3 * nq] = seeds
    P[:, -1] = beta
    return P


class _Stepper:
    """The compiled iteration on many targets: mapped calls on chunks (padded), or the
    solver's own single call when only a few remain (the same arithmetic either way)."""

    def __init__(self, nlp, P, threads: int, chunk: int) -> None:
        self.nlp, self.P, self.chunk, self.threads = nlp, P, chunk, threads

    def __call__(self, Q, rows):

        n = Q.shape[0]
        Qn, E = np.empty_like(Q), np.empty((n, 12))
        if n <= FEW:
            for k in range(n):
                self.nlp._p[:] = self.P[rows[k]]
                Qn[k], E[k] = self.nlp._step(Q[k])
            return Qn, E
        c = chunk_size(n, self.chunk)
        call = self.nlp._maps.get((c, self.threads))
        if call is None:
            call = self.nlp._maps[c, self.threads] = MappedCall(self.nlp._fn, c, self.threads)
        q_in, p_in = call.inputs
        for s in range(0, n, c):
            e = min(n, s + c)
            q_in[: e - s], p_in[: e - s] = Q[s:e], self.P[rows[s:e]]
            q_in[e - s:], p_in[e - s:] = Q[e - 1], self.P[rows[e - 1]]
            q_out, e_out = call()
            Qn[s:e], E[s:e] = q_out[: e - s], e_out[: e - s]
        return Qn, E


#: open targets at most that take the single call instead of a mapped one
FEW = 4


def _met(nlp, E):
    ep = np.sqrt(np.einsum("ij,ij->i", E[:, :3], E[:, :3]))
    eo = np.sqrt(np.einsum("ij,ij->i", E[:, 3:], E[:, 3:]))
    return (ep < 0.5 * nlp.position_tolerance) & (eo < 0.5 * nlp.orientation_tolerance)


def _cost(Q, w, r, seeds, rows, beta):
    c = np.abs(Q - r) @ w
    if beta > 0.0:
        d = Q - seeds[rows]
        c = c + beta * np.einsum("ij,ij->i", d, d)
    return c


def _polish(nlp, step, Q, rows, w, r, seeds, beta, targets, P):
    """``polish_calls`` more calls where each keeps the pose and lowers the cost; then the
    optional CasADi polish per target."""
    cost = _cost(Q, w, r, seeds, rows, beta)
    keep = np.ones(Q.shape[0], dtype=bool)
    for _ in range(nlp.polish_calls):
        idx = np.flatnonzero(keep)
        if idx.size == 0:
            break
        Q2, E2 = step(Q[idx], rows[idx])
        c2 = _cost(Q2, w, r, seeds, rows[idx], beta)
        ok = _met(nlp, E2) & (c2 < cost[idx])
        Q[idx[ok]], cost[idx[ok]] = Q2[ok], c2[ok]
        keep[idx[~ok]] = False
    if nlp._nlpsol is not None:
        for k, i in enumerate(rows):
            sd = None if seeds is None else seeds[i]
            Q[k] = nlp._polish(Q[k], P[i], targets[i], float(cost[k]), (w, r, sd, beta))
    return Q


def _fill(nlp, out, targets, weights, solved, Q_final, best_q, active, n_starts):

    has_best = np.isfinite(best_q).all(axis=1)
    unsolved = active & ~solved
    for i in np.flatnonzero(unsolved & ~has_best):
        out.detail[i] = "wrist centre out of reach"
    Q = np.where(solved[:, None], Q_final, best_q)
    rows = np.flatnonzero(solved | (unsolved & has_best))
    if rows.size == 0:
        return
    pe, oe = pose_errors_batch(fk_rows(nlp.robot, Q[rows]), targets[rows])
    w, r = weights.joint_weights(nlp.n), weights.reference_posture(nlp.n)
    out.q[rows], out.pe[rows], out.oe[rows] = Q[rows], pe, oe
    out.cost[rows] = np.abs(Q[rows] - r) @ w
    for k, i in enumerate(rows):
        if not solved[i]:
            out.status[i] = IKStatus.NO_CONVERGENCE
            out.detail[i] = f"pose not met from {n_starts} starts"
        elif pe[k] > nlp.position_tolerance or oe[k] > nlp.orientation_tolerance:
            out.status[i], out.detail[i] = IKStatus.NO_CONVERGENCE, nlp.lost_precision
        else:
            out.status[i] = IKStatus.SOLVED
