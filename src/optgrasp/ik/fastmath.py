"""Polynomial ``atan2`` and ``acos`` for CasADi expressions, accurate to about 1e-11 rad,
and ``fmin``/``fmax`` that compile to inline code.

The closed-form search of :mod:`optgrasp.ik.justina_search` ranks hundreds of
candidate configurations per target and spends most of its time in the C
library's ``atan2``. Ranking needs no correctly rounded angles: these versions
are a few multiplications and two divisions, branch-free in the generated C.
The configuration a search returns is always evaluated again with the exact
functions, so only the choice among candidates can differ (by less than the
error bound :data:`MAX_ERROR`).

``atan(t)`` for ``|t| <= tan(pi/8)`` is ``t P(t^2)`` with the least-maximum-error
coefficients below (fitted to numpy's ``arctan``); wider arguments are reduced
with ``atan(t) = pi/4 + atan((t - 1) / (t + 1))`` and the octant symmetries.
"""

from __future__ import annotations

import math

import casadi as ca

#: coefficients of P in ``atan(t) ~ t P(t^2)`` on ``|t| <= tan(pi/8)``
ATAN_COEFFS = (0.9999999998481695, -0.3333332999064535, 0.19999786241516626,
               -0.14279647721478436, 0.11021707571910279, -0.08368897743663357,
               0.045512096270817065)
#: bound (rad) on the error of :func:`atan2` and :func:`acos` checked by the tests
MAX_ERROR = 1e-11
_TAN_PI_8 = math.tan(math.pi / 8)


def fmax(a, b):
    """``max(a, b)`` as a comparison and a select, which gcc inlines (the C library's
    ``fmax``, what CasADi emits, is a function call); ``b`` when either is NaN."""
    return ca.if_else(a > b, a, b)


def fmin(a, b):
    """``min(a, b)`` as :func:`fmax` does it; ``b`` when either is NaN."""
    return ca.if_else(a < b, a, b)


def _atan_unit(t):
    """atan of ``0 <= t <= 1``."""
    big = t > _TAN_PI_8                   # 1.0 or 0.0: arithmetic instead of selects
    u = t + big * ((t - 1.0) / (t + 1.0) - t)
    s = u * u
    p = ATAN_COEFFS[-1]
    for c in reversed(ATAN_COEFFS[:-1]):
        p = p * s + c
    return u * p + big * (math.pi / 4)


def atan2(y, x):
    """``atan2(y, x)`` in ``[-pi, pi]`` (rad) for CasADi scalars; 0 at the origin.

    Branch-free: the octant is undone with 0/1 comparisons as factors."""
    ax, ay = ca.fabs(x), ca.fabs(y)
    gap = ca.fabs(ax - ay)
    lo, hi = 0.5 * (ax + ay - gap), 0.5 * (ax + ay + gap)
    r = _atan_unit(lo / (hi + 1e-300))
    r = r + (ay > ax) * (math.pi / 2 - 2.0 * r)
    r = r + (x < 0.0) * (math.pi - 2.0 * r)
    return r * (1.0 - 2.0 * (y < 0.0))


def acos(c):
    """``acos(c)`` in ``[0, pi]`` (rad) for CasADi scalars with ``-1 <= c <= 1``."""
    return atan2(ca.sqrt((1.0 - c) * (1.0 + c)), c)
