"""The whole closed-form search of Justina's IK as one CasADi function (compiled to C).

For one target, :func:`search_function` scores the 8 branches of
:mod:`optgrasp.ik.justina_branches` on a coarse grid of ``m`` values of the
redundancy parameter ``q1`` (a loop in C), keeps for every branch its best
sample (lowest cost among the in-limit ones, else the least limit violation)
and refines the ``top`` best branches by a golden-section search of ``iters``
steps between the neighbours of their best sample. The answer is the best
point evaluated anywhere, coarse or refined, so it is never worse than the
coarse grid, and more steps never make it worse. One call from Python, no Python
loop; ``solve_ik_batch`` maps the compiled function over many targets.

Cost in C: candidates are ranked with the polynomial angles of
:mod:`optgrasp.ik.fastmath` (error below 1e-11 rad) and only the winner is
evaluated with the C library's; each branch's golden-section step is one small C
function called ``iters`` times (a switch picks the branch), not ``iters``
inlined copies; out of reach, a conditional skips everything after the grid.

Branch ``b`` has wrist sign ``b // 4``, q4 sign ``(b // 2) % 2`` and q3 sign
``b % 2`` (0: positive, 1: negative), as in :func:`all_branches_np`.
"""

from __future__ import annotations

import math

import casadi as ca

from optgrasp.ik.justina_branches import L1, L2, L3, A, CasadiOps, FastCasadiOps, branches

#: violation (rad) counted as rounding, as the grid search does
LIMIT_SLACK = 1e-7
#: score offset of a configuration outside the limits (above any in-limit cost)
INFEASIBLE = 1e3
_INVPHI = (math.sqrt(5.0) - 1.0) / 2.0


def _params(kind=ca.SX):
    """Symbols (``kind``: SX or MX) of the target (DH frame 0, 3 x 4) and the cost
    settings."""
    T = kind.sym("T", 3, 4)
    lo, hi, w, r, seed = (kind.sym(n, 7) for n in ("lo", "hi", "w", "r", "seed"))
    return [T, lo, hi, w, r, seed, kind.sym("sw")]


def _score(qv, exists, lo, hi, w, r, seed, sw, penalty=None, seeded=True):
    """Cost of ``qv`` when within the limits (up to LIMIT_SLACK), else INFEASIBLE + violation
    (1e6 for a branch that does not exist); with ``penalty`` also the merit
    ``cost + penalty * violation`` that ranks samples next to narrow in-limit windows."""
    # sum_i max(lo_i - q_i, 0) + max(q_i - hi_i, 0), branch-free: (|q - mid| - half)_+
    d = ca.fabs(qv - 0.5 * (lo + hi)) - 0.5 * (hi - lo)
    viol = ca.if_else(exists, ca.sum1(0.5 * (d + ca.fabs(d))), 1e6)
    cost = ca.sum1(w * ca.fabs(qv - r))
    if seeded:                  # without it, the variant for sw = 0 (the same numbers)
        cost = cost + sw * ca.sumsqr(qv - seed)
    score = ca.if_else(viol <= LIMIT_SLACK, cost, INFEASIBLE + viol)
    return score if penalty is None else (score, cost + penalty * viol)


def _geometry(T):
    R = [[T[i, j] for j in range(3)] for i in range(3)]
    return R, [T[i, 3] - L3 * T[i, 2] for i in range(3)]


def sample_function(penalty: float, seeded: bool = True) -> ca.Function:
    """``(x, T, lo, hi, w, r, seed, sw) -> (scores[8], merits[8])`` of the 8 branches at
    ``q1 = x`` (see :func:`_score`), with the polynomial angles of
    :class:`~optgrasp.ik.justina_branches.FastCasadiOps`."""
    ops, P = FastCasadiOps(), _params()
    x = ca.SX.sym("x")
    R, wc = _geometry(P[0])
    scores, merits = [], []
    parts = [branches(ops, R, wc, x, s4, s3) for s4 in (1.0, -1.0) for s3 in (1.0, -1.0)]
    for b in range(8):
        part = parts[b % 4]
        s, mer = _score(ca.vertcat(*part[b // 4]), part[2], *P[1:], penalty=penalty,
                        seeded=seeded)
        scores.append(s)
        merits.append(mer)
    return ca.Function(f"justina_samples{'_seeded' * seeded}", [x] + P,
                       ca.cse([ca.vertcat(*scores), ca.vertcat(*merits)]))


def branch_function() -> ca.Function:
    """``(x, s4, s3, wrist, T, lo, hi, w, r, seed, sw) -> (score, q[7])`` of one branch
    chosen by its signs (``wrist`` 0 or 1) at ``q1 = x``, with the exact angles."""
    ops, P = CasadiOps(), _params()
    x, s4, s3, wrist = (ca.SX.sym(n) for n in ("x", "s4", "s3", "wrist"))
    R, wc = _geometry(P[0])
    first, second, ok = branches(ops, R, wc, x, s4, s3)
    qv = ca.vertcat(*[ca.if_else(wrist, b, a) for a, b in zip(first, second, strict=True)])
    return ca.Function("justina_branch", [x, s4, s3, wrist] + P,
                       ca.cse([_score(qv, ok, *P[1:]), qv]))


def _signs(b: int) -> tuple[float, float, float]:
    return (1.0, -1.0)[(b // 2) % 2], (1.0, -1.0)[b % 2], float(b // 4)


def _fast_score(b: int, x, P, seeded: bool):
    """Score (polynomial angles) of branch ``b`` at ``q1 = x``, its signs as constants."""
    s4, s3, wrist = _signs(b)
    R, wc = _geometry(P[0])
    part = branches(FastCasadiOps(), R, wc, x, s4, s3)
    return _score(ca.vertcat(*part[int(wrist)]), part[2], *P[1:], seeded=seeded)


def _pick(better, new, old):
    """Elementwise ``new if better else old`` over tuples of SX."""
    return tuple(ca.if_else(better, a, b) for a, b in zip(new, old, strict=True))


def pick_function(m: int, top: int) -> ca.Function:
    """``(q1[m], S[8 x m], M[8 x m]) -> (best[5], picks[5 x top])``: ``best`` is the lowest
    score of the grid ``q1`` as ``(score, q1, s4, s3, wrist)``; column ``k`` of ``picks`` is
    ``(s4, s3, wrist, left, right, b)`` of the branch ``b`` with the ``k``-th lowest merit
    ``M`` at its best sample (by ``S``), between the neighbours of that sample."""
    q1, S, M = ca.SX.sym("q1", m), ca.SX.sym("S", 8, m), ca.SX.sym("M", 8, m)
    best = []                   # per branch, its best sample: (score, q1, merit, left, right)
    for b in range(8):
        score, at = S[b, 0], 0.0            # the first lowest score and its index
        for k in range(1, m):
            score, at = _pick(S[b, k] < score, (S[b, k], float(k)), (score, at))
        hit = [at == k for k in range(m)]   # 1.0 at the index: sums of hit * value pick it
        best.append((score,) + tuple(
            sum(h * v for h, v in zip(hit, values, strict=True))
            for values in ([q1[k] for k in range(m)], [M[b, k] for k in range(m)],
                           [q1[max(k - 1, 0)] for k in range(m)],
                           [q1[min(k + 1, m - 1)] for k in range(m)])))
    overall = best[0][:2] + _signs(0)                # (score, x, s4, s3, wrist)
    for b in range(1, 8):
        overall = _pick(best[b][0] < overall[0], best[b][:2] + _signs(b), overall)
    # rank by merit: a branch whose best sample is just outside a narrow in-limit window
    # competes with the in-limit ones
    merits, picks = [c[2] for c in best], []
    for _ in range(top):
        sel = (merits[0], 0.0) + _signs(0) + best[0][3:]
        for b in range(1, 8):
            sel = _pick(merits[b] < sel[0], (merits[b], float(b)) + _signs(b) + best[b][3:],
                        sel)
        merits = [ca.if_else(sel[1] == b, math.inf, merits[b]) for b in range(8)]
        picks.append(ca.vertcat(*sel[2:], sel[1]))
    return ca.Function("justina_pick", [q1, S, M], [ca.vertcat(*overall), ca.horzcat(*picks)])


def _golden_state(a, b, c, d, fc, fd):
    """The state ``(a, b, c, d, fc, fd, f_best, x_best)`` of a golden-section search."""
    first = fc <= fd
    return ca.vertcat(a, b, c, d, fc, fd, ca.if_else(first, fc, fd), ca.if_else(first, c, d))


def _golden_branch(b: int, iters: int, seeded: bool) -> ca.Function:
    """``(left, right, T, lo, hi, w, r, seed, sw) -> (f_best, x_best)``: ``iters``
    golden-section steps on the (polynomial-angle) score of branch ``b`` between ``left``
    and ``right``; the steps are calls of one C function."""
    P = _params()
    a, b_ = ca.SX.sym("left"), ca.SX.sym("right")
    c, d = b_ - _INVPHI * (b_ - a), a + _INVPHI * (b_ - a)
    tag = f"{b}{'_seeded' * seeded}"
    init = ca.Function(f"justina_golden_init_{tag}", [a, b_] + P,
                       ca.cse([_golden_state(a, b_, c, d, _fast_score(b, c, P, seeded),
                                             _fast_score(b, d, P, seeded))]))
    X = ca.SX.sym("X", 8)
    a, b_, c, d, fc, fd, fbest, xbest = (X[i] for i in range(8))
    left = fc < fd
    a, b_ = ca.if_else(left, a, c), ca.if_else(left, d, b_)
    x = ca.if_else(left, b_ - _INVPHI * (b_ - a), a + _INVPHI * (b_ - a))
    fx = _fast_score(b, x, P, seeded)
    c, d = ca.if_else(left, x, d), ca.if_else(left, c, x)
    fc, fd = ca.if_else(left, fx, fd), ca.if_else(left, fc, fx)
    better = fx < fbest
    nxt = ca.vertcat(a, b_, c, d, fc, fd, ca.if_else(better, fx, fbest),
                     ca.if_else(better, x, xbest))
    step = ca.Function(f"justina_golden_step_{tag}", [X] + P, ca.cse([nxt]))
    ends, P_mx = [ca.MX.sym("left"), ca.MX.sym("right")], _params(ca.MX)
    state = init(*ends, *P_mx)
    for _ in range(iters):
        state = step(state, *P_mx)
    return ca.Function(f"justina_golden_{tag}", ends + P_mx, [state[6], state[7]])


def golden_function(iters: int, seeded: bool = True) -> ca.Function:
    """``(pick[6], T, lo, hi, w, r, seed, sw) -> (f_best, x_best)``: the golden-section
    search of :func:`_golden_branch` on the branch ``pick[5]`` between ``pick[3]`` and
    ``pick[4]`` (a switch over the 8 branches in C, each with its signs folded in)."""
    per_branch = [_golden_branch(b, iters, seeded) for b in range(8)]
    switch = ca.Function.conditional(f"justina_golden_switch{'_seeded' * seeded}", per_branch,
                                     per_branch[0])
    pick, P_mx = ca.MX.sym("pick", 6), _params(ca.MX)
    f, x = switch(pick[5], pick[3], pick[4], *P_mx)
    return ca.Function(f"justina_golden{'_seeded' * seeded}", [pick] + P_mx, [f, x])


def finish_function(top: int) -> ca.Function:
    """``(best[5], picks[6 x top], G[2 x top], T, lo, hi, w, r, seed, sw) -> (q[7], score,
    cost)``: the lowest of the grid's best and the golden searches' ``G = (f_best, x_best)``,
    evaluated again with the exact angles: ``q`` clipped into the limits, its ``score`` and
    ``cost = sum w |q - r|``."""
    P = _params()
    best, picks, G = ca.SX.sym("best", 5), ca.SX.sym("picks", 6, top), ca.SX.sym("G", 2, top)
    overall = tuple(best[i] for i in range(5))
    for k in range(top):
        cand = (G[0, k], G[1, k], picks[0, k], picks[1, k], picks[2, k])
        overall = _pick(cand[0] < overall[0], cand, overall)
    score, q = branch_function()(*overall[1:], *P)
    q = ca.fmin(ca.fmax(q, P[1]), P[2])
    cost = ca.sum1(P[3] * ca.fabs(q - P[4]))
    return ca.Function("justina_finish", [best, picks, G] + P, [q, score, cost])


def grid_function(m: int) -> ca.Function:
    """``(T[3x4], lo1, hi1, c4_min) -> (q1[m], length)``: ``m`` values of ``q1`` spread
    evenly over the set where the wrist centre of ``T`` (DH frame 0) is within reach of an
    elbow with ``cos q4 >= c4_min`` and ``lo1 <= q1 <= hi1``, first and last ends included,
    and the total length (rad) of that set (0: out of reach).

    With ``d^2(q1) = |W|^2 + a^2 - 2 a rho cos(q1 - phi)`` the set is
    ``u_lo <= |q1 - phi| <= u_hi`` (mod 2 pi): up to six pieces once clipped to the limits,
    which touch at most at their ends, so no merging is needed.
    """
    T, lo1, hi1, c4min = ca.SX.sym("T", 3, 4), ca.SX.sym("lo1"), ca.SX.sym("hi1"), \
        ca.SX.sym("c4min")
    wx, wy, wz = (T[i, 3] - L3 * T[i, 2] for i in range(3))
    d2_min = L1 * L1 + L2 * L2 + 2 * L1 * L2 * c4min
    d2_max = (L1 + L2) ** 2
    w2 = wx * wx + wy * wy + wz * wz + A * A
    rho = ca.sqrt(wx * wx + wy * wy)
    on_axis = rho * A < 1e-15
    den = ca.if_else(on_axis, 1.0, 2 * A * rho)
    cmin, cmax = (w2 - d2_max) / den, (w2 - d2_min) / den
    u_lo, u_hi = ca.acos(ca.fmin(1.0, ca.fmax(-1.0, cmax))), ca.acos(ca.fmax(-1.0, ca.fmin(
        1.0, cmin)))
    phi = ca.atan2(wy, wx)
    some = ca.if_else(on_axis, (d2_min <= w2) * (w2 <= d2_max), (cmin <= 1.0) * (cmax >= -1.0))
    pieces = []
    for k in (-1, 0, 1):
        for side, (a, b) in enumerate(((phi - u_hi, phi - u_lo), (phi + u_lo, phi + u_hi))):
            a, b = ca.fmax(a + 2 * math.pi * k, lo1), ca.fmin(b + 2 * math.pi * k, hi1)
            keep = some * (a <= b) * (1 - on_axis)
            if k == 0 and side == 1:        # on the axis: the whole q1 range
                a, b = ca.if_else(on_axis, lo1, a), ca.if_else(on_axis, hi1, b)
                keep = some * (a <= b)
            pieces.append((a, ca.if_else(keep, b - a, 0.0)))
    total = sum(length for _, length in pieces)
    q1 = []
    for j in range(m):
        t = total * j / (m - 1)
        x, done, start = pieces[0][0], 0.0, 0.0
        for a, length in pieces:
            inside = (1 - done) * (t >= start) * (t <= start + length) * (length > 0)
            x = ca.if_else(inside, a + (t - start), x)
            done = done + inside
            start = start + length
        q1.append(x)
    # the ends exactly: the start of the first non-empty piece, the end of the last
    first, end = pieces[-1][0], pieces[0][0] + pieces[0][1]
    for (a, length), (a2, length2) in zip(reversed(pieces), pieces, strict=True):
        first = ca.if_else(length > 0, a, first)
        end = ca.if_else(length2 > 0, a2 + length2, end)
    q1[0], q1[-1] = first, end
    return ca.Function("justina_grid", [T, lo1, hi1, c4min], [ca.vertcat(*q1), total])


def search_function(m: int, top: int = 4, iters: int = 12, penalty: float = 2.0) -> ca.Function:
    """``(T[3x4], lo, hi, w, r, seed, sw, c4_min) -> (q[7], score, length, cost)``.

    ``T`` is the tool pose in DH frame 0 (rotation, then position), ``lo``/``hi``
    the joint limits, ``w`` the per-joint cost weights, ``r`` the reference
    posture, ``seed`` and ``sw`` the quadratic seed pull, ``c4_min`` the cosine of the
    largest elbow angle. ``score`` is the cost of ``q`` when it is within the limits (up to
    ``LIMIT_SLACK``), else ``INFEASIBLE`` plus the least violation found; ``length`` is
    that of the reachable ``q1`` set (0: the wrist centre is out of reach, ``q`` is junk).
    ``q`` is clipped into the limits and ``cost = sum_i w_i |q_i - r_i|`` (the thesis cost
    without the seed term). Candidates are ranked with polynomial angles
    (:mod:`optgrasp.ik.fastmath`); ``q``, ``score`` and ``cost`` are exact.
    """
    T, *rest = _params(ca.MX)
    c4min = ca.MX.sym("c4min")
    q1, length = grid_function(m)(T, rest[0][0], rest[1][0], c4min)
    name = f"justina_search_{m}_{top}_{iters}_{penalty:g}".replace(".", "p")
    # the search runs only when the wrist centre is in reach (a conditional call in C)
    # a switch in C: nothing after the grid out of reach, the seed term only where sw > 0
    top = min(top, 8)
    search = ca.Function.conditional(
        f"{name}_switch", [_out_of_reach(m), _in_reach(m, top, iters, penalty, False),
                           _in_reach(m, top, iters, penalty, True)], _out_of_reach(m))
    case = (length > 0.0) * (1.0 + (rest[5] > 0.0))
    q, score, cost = search(case, q1, T, *rest)
    return ca.Function(name, [T] + rest + [c4min], [q, score, length, cost],
                       ["T", "lo", "hi", "w", "r", "seed", "sw", "c4min"],
                       ["q", "score", "length", "cost"])


def _in_reach(m: int, top: int, iters: int, penalty: float, seeded: bool) -> ca.Function:
    """``(q1[m], T, lo, hi, w, r, seed, sw) -> (q, score, cost)``: the grid, the golden
    searches and the exact evaluation of the best point (see :func:`search_function`)."""
    q1, (T, *rest) = ca.MX.sym("q1", m), _params(ca.MX)
    grid = sample_function(penalty, seeded).map(m, [False] + [True] * 7, [False, False], {})
    S, M = grid(q1.T, T, *rest)
    best, picks = pick_function(m, top)(q1, S, M)
    golden = golden_function(iters, seeded).map(top, [False] + [True] * 7, [False, False],
                                                {})
    G = ca.vertcat(*golden(picks, T, *rest))
    q, score, cost = finish_function(top)(best, picks, G, T, *rest)
    return ca.Function(f"justina_in_reach{'_seeded' * seeded}", [q1, T] + rest,
                       [q, score, cost])


def _out_of_reach(m: int) -> ca.Function:
    """What :func:`_in_reach` is replaced by out of reach: zeros, a score above any
    configuration's."""
    q1, (T, *rest) = ca.MX.sym("q1", m), _params(ca.MX)
    return ca.Function("justina_out_of_reach", [q1, T] + rest,
                       [ca.MX.zeros(7), ca.MX(INFEASIBLE + 1e6), ca.MX(0.0)])
