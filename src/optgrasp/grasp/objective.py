"""The grasp NLP's objective: its weighted terms, and the gradient and the Hessian model
the SQP of :mod:`optgrasp.grasp.nlp` steps on.

The terms that are not quadratic in ``x`` (the smoothed thesis cost, the limits, gravity
and clearance terms) have their gradient and the diagonal of their Hessian model computed
by one CasADi function, generated as C and cached on disk like the residual
(:mod:`optgrasp.ik.compiled`); the weights and references enter as parameters, so the
function is built once per arm size. Joint values in rad, lengths in m (``x`` in the
units of :class:`~optgrasp.grasp.layout.Layout`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from optgrasp.grasp.layout import LENGTH_SCALE, N_THETA, Layout
from optgrasp.ik.compiled import compiled

#: Free clearance per side (in clearance floors) below which the clearance term counts.
CLEARANCE_COMFORT = 2.0


@dataclass(frozen=True)
class CostModel:
    """Weights and references of the grasp objective (see :mod:`optgrasp.grasp.planner`).

    ``joint_w``/``joint_ref``: the thesis' per-joint weights (alpha included)
    and reference posture; ``q_current`` (or None) with ``travel``; the rest
    are plain weights; ``s_norm``/``h_norm`` (m) normalise the centring term.
    The gravity term is ``sin^2(alpha)``, or ``cos^2(alpha)`` when ``upright`` (a top
    grasp of a tall object, whose approach is then along gravity). The clearance term
    is ``clearance * (max(0, comfort - c) / floor)^2`` for the free clearance per side
    ``c = c0 + slope * theta[k]`` (m; ``clear_model = (c0, slope, k)`` of
    :func:`optgrasp.grasp.candidates.clearance_model`), ``floor`` = ``clear_floor`` and
    ``comfort`` = :data:`CLEARANCE_COMFORT` floors: zero while the fingers leave the
    object room, growing as a deeper grasp takes it toward the floor (which the bounds
    keep).
    """

    joint_w: NDArray[np.float64]
    joint_ref: NDArray[np.float64]
    q_current: NDArray[np.float64] | None
    travel: float
    approach: float
    limits: float
    centring: float
    gravity: float
    mid: NDArray[np.float64]
    half_range: NDArray[np.float64]
    s_norm: float
    h_norm: float
    mu: float = 1e-2
    upright: bool = False
    clearance: float = 0.0
    clear_model: tuple[float, float, int] = (math.inf, 0.0, 3)
    clear_floor: float = 1.0

    def _clearance(self, x: NDArray[np.float64], n: int) -> tuple[float, float, int]:
        """(shortfall below comfort / floor, its derivative by x[i], i)."""
        c0, slope, k = self.clear_model
        i = Layout(n).theta.start + k
        if not math.isfinite(c0) or self.clearance == 0.0:
            return 0.0, 0.0, i
        c = c0 + slope * LENGTH_SCALE * float(x[i])
        short = max(0.0, CLEARANCE_COMFORT * self.clear_floor - c) / self.clear_floor
        return short, (-slope * LENGTH_SCALE / self.clear_floor if short > 0 else 0.0), i

    def terms(self, x: NDArray[np.float64], n: int) -> dict[str, float]:
        """Each weighted term of the objective at ``x`` (smooth |.| replaced by the exact one)."""
        L = Layout(n)
        q, qp, ql = x[L.q], x[L.q_pre], x[L.q_lift]
        u = (x[L.joints].reshape(3, n) - self.mid) / self.half_range
        out = {
            "joint": float(np.abs(q - self.joint_ref) @ self.joint_w),
            "travel": 0.0 if self.q_current is None else
            self.travel * float(np.sum((q - self.q_current) ** 2)),
            "approach": self.approach * float(np.sum((qp - q) ** 2) + np.sum((ql - q) ** 2)),
            "limits": self.limits * float(np.sum(u ** 4)) / (3 * n),
            "centring": self.centring * float((LENGTH_SCALE * x[L.s] / self.s_norm) ** 2
                                              + (LENGTH_SCALE * x[L.h] / self.h_norm) ** 2),
            "gravity": self.gravity * (math.cos(float(x[L.alpha])) ** 2 if self.upright
                                       else math.sin(float(x[L.alpha])) ** 2),
            "clearance": self.clearance * self._clearance(x, n)[0] ** 2,
        }
        return out

    def _quadratic(self, n: int) -> tuple[NDArray, NDArray]:
        """``(H0, g0)`` of the objective's terms that are quadratic in x (travel, approach,
        centring): their gradient is ``H0 x + g0``, their Hessian ``H0``; read-only arrays
        shared by the models with the same weights (the planner makes one per start)."""
        q_now = None if self.q_current is None or self.travel <= 0 else \
            tuple(float(v) for v in np.asarray(self.q_current, float))
        return _quadratic_part(n, float(self.travel), q_now, float(self.approach),
                               float(self.centring), float(self.s_norm), float(self.h_norm))

    def _prepared(self, n: int) -> tuple:
        """What :meth:`model` uses at every call, built once per model and arm size: the
        quadratic part ``(H0, g0)`` and the parameters of :func:`model_function`."""
        cache = self.__dict__.setdefault("_prepared_cache", {})
        if n not in cache:
            H0, g0 = self._quadratic(n)
            cache[n] = (H0, g0, self._model_params(n))
        return cache[n]

    def _model_params(self, n: int) -> NDArray[np.float64]:
        """The parameter vector of :func:`model_function` (layout :func:`_model_parts`)."""
        c0, slope, k = self.clear_model
        on = math.isfinite(c0) and self.clearance != 0.0
        onehot = np.zeros(N_THETA)
        if on:
            onehot[k] = 1.0
        c = self.limits / (3 * n)
        hr = np.tile(self.half_range, 3)
        parts = (self.joint_w, self.joint_ref, [self.mu], np.tile(self.mid, 3), hr,
                 [c * 4, c * 12], [self.gravity, -1.0 if self.upright else 1.0],
                 [self.clearance if on else 0.0, c0 if on else 0.0,
                  slope * LENGTH_SCALE if on else 0.0, self.clear_floor], onehot)
        return np.concatenate([np.asarray(v, float).reshape(-1) for v in parts])

    def model(self, x: NDArray[np.float64], n: int) -> tuple[NDArray, NDArray]:
        """Gradient and a positive semi-definite Hessian model of the smoothed objective."""
        H0, g0, params = self._prepared(n)
        g_extra, h_extra = _model_call(n)(x, params)
        g = H0 @ x
        g += g0
        g += g_extra
        H = H0.copy()
        H.reshape(-1)[:: x.size + 1] += h_extra      # H's diagonal
        return g, H


@functools.lru_cache(maxsize=256)
def _quadratic_part(n: int, travel: float, q_current: tuple[float, ...] | None,
                    approach: float, centring: float, s_norm: float,
                    h_norm: float) -> tuple[NDArray, NDArray]:
    """:meth:`CostModel._quadratic` of these weights (``q_current`` None: no travel term)."""
    L = Layout(n)
    m = L.size
    H, g0 = np.zeros((m, m)), np.zeros(m)
    idx = np.arange(L.q.start, L.q.stop)
    if q_current is not None:
        H[idx, idx] += 2 * travel
        g0[L.q] -= 2 * travel * np.asarray(q_current, float)
    if approach > 0:
        for sl in (L.q_pre, L.q_lift):
            j = np.arange(sl.start, sl.stop)
            H[j, j] += 2 * approach
            H[idx, idx] += 2 * approach
            H[idx, j] -= 2 * approach
            H[j, idx] -= 2 * approach
    ks, kh = LENGTH_SCALE / s_norm, LENGTH_SCALE / h_norm
    H[L.s, L.s] += 2 * centring * ks * ks
    H[L.h, L.h] += 2 * centring * kh * kh
    H.flags.writeable = g0.flags.writeable = False
    return H, g0


def _model_parts(n: int) -> tuple[int, ...]:
    """Sizes of the parts of :func:`model_function`'s parameter vector, in order: joint
    weights and reference (n each), mu, mid and half range over the three configurations
    (3n each), the limits term's two factors, gravity and its sign, the clearance weight,
    c0, slope (per unit of x), floor, and the one-hot index of the clearance's theta."""
    return (n, n, 1, 3 * n, 3 * n, 2, 2, 4, N_THETA)


def model_function(n: int) -> ca.Function:
    """``(x, c) -> (g, h)``: the gradient ``g`` of the objective's non-quadratic terms and
    the diagonal ``h`` of their Hessian model (the majoriser of the smoothed |q - ref|, the
    exact curvature of the limits term, gravity's and the clearance's, clipped at zero)."""
    L = Layout(n)
    x = ca.SX.sym("x", L.size)
    c = ca.SX.sym("c", sum(_model_parts(n)))
    cuts = np.cumsum((0,) + _model_parts(n))
    w, ref, mu, mid, hr, lim, grav, clear, onehot = (
        c[int(a):int(b)] for a, b in zip(cuts[:-1], cuts[1:], strict=True))
    d = x[L.q] - ref
    r = ca.sqrt(d * d + mu * mu)
    u = (x[L.joints] - mid) / hr
    g_joints = lim[0] * u ** 3 / hr
    h_joints = lim[1] * u ** 2 / (hr * hr)
    g_joints[:n] += w * d / r
    # curvature of the quadratic majoriser of |d| at d (reweighted least squares): the
    # true curvature mu^2 / r^3 vanishes away from zero and would give huge steps
    h_joints[:n] += w / r
    a2 = 2 * x[L.alpha]
    unit = ca.DM([0.0, 1.0, 0.0, 0.0])      # alpha's place in theta
    g_theta = unit * (grav[1] * grav[0] * ca.sin(a2))
    h_theta = unit * (2 * grav[0] * ca.fmax(grav[1] * ca.cos(a2), 0.0))
    weight, c0, slope, floor = clear[0], clear[1], clear[2], clear[3]
    free = c0 + slope * ca.dot(onehot, x[L.theta])
    short = ca.fmax(0.0, CLEARANCE_COMFORT * floor - free) / floor
    dshort = ca.if_else(short > 0, -slope / floor, 0.0)
    g_theta += onehot * (2 * weight * short * dshort)
    h_theta += onehot * (2 * weight * dshort * dshort)
    return ca.Function(f"grasp_objective_{n}", [x, c],
                       [ca.vertcat(g_joints, g_theta), ca.vertcat(h_joints, h_theta)],
                       ["x", "c"], ["g", "h"])


class _ModelCall:
    """:func:`model_function` (compiled) called on preallocated arrays; ``__call__(x, c)``
    returns ``(g, h)`` owned by this object (overwritten by the next call)."""

    def __init__(self, n: int) -> None:
        fn = compiled(model_function(n), tag="grasp-objective")
        m = Layout(n).size
        self._x, self._c = np.zeros(m), np.zeros(sum(_model_parts(n)))
        self.g, self.h = np.zeros(m), np.zeros(m)
        self._buf, self._run = fn.buffer()
        for i, arr in enumerate((self._x, self._c)):
            self._buf.set_arg(i, memoryview(arr))
        for i, arr in enumerate((self.g, self.h)):
            self._buf.set_res(i, memoryview(arr))

    def __call__(self, x: NDArray, c: NDArray) -> tuple[NDArray, NDArray]:
        self._x[:] = x
        self._c[:] = c
        self._run()
        return self.g, self.h


_CALLS: dict[int, _ModelCall] = {}


def _model_call(n: int) -> _ModelCall:
    call = _CALLS.get(n)
    if call is None:
        call = _CALLS[n] = _ModelCall(n)
    return call
