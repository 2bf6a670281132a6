"""Polynomial ``atan2``, ``acos``, ``sin`` and ``cos`` for CasADi expressions (accurate to
about 1e-11), and ``fmin``/``fmax`` that compile to inline code.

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
#: pi/2 split in two for an exact-enough reduction ``x - k pi/2`` (Cody and Waite)
_PIO2_HI, _PIO2_LO = 1.5707963267341256, 6.077100506506192e-11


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


def _quadrant(x):
    """``(k mod 4, r)`` with ``x = k pi/2 + r``, ``|r| <= pi/4`` (rounding aside)."""
    k = ca.floor(x * (2.0 / math.pi) + 0.5)
    r = (x - k * _PIO2_HI) - k * _PIO2_LO
    return k - 4.0 * ca.floor(0.25 * k), r


def _sin_cos_reduced(r):
    """Taylor series of sin and cos on ``|r| <= pi/4`` (degrees 13 and 14: error < 1e-13)."""
    s2 = r * r
    sp, cp = 1.0 / math.factorial(13), 1.0 / math.factorial(14)
    for n in range(11, 0, -2):
        sp = sp * s2 * (-1.0) + 1.0 / math.factorial(n)
        cp = cp * s2 * (-1.0) + 1.0 / math.factorial(n + 1)
    return r * sp, cp * s2 * (-1.0) + 1.0


def sin(x):
    """``sin(x)`` for CasADi scalars of moderate size (error < 1e-13 for ``|x| < 100``)."""
    q, r = _quadrant(x)
    s, c = _sin_cos_reduced(r)
    swap = (q == 1.0) + (q == 3.0)
    return (1.0 - 2.0 * (q >= 2.0)) * (s + swap * (c - s))


def cos(x):
    """``cos(x)`` as :func:`sin` computes it (the two share their reduction after CSE)."""
    q, r = _quadrant(x)
    s, c = _sin_cos_reduced(r)
    swap = (q == 1.0) + (q == 3.0)
    return (1.0 - 2.0 * ((q == 1.0) + (q == 2.0))) * (c + swap * (s - c))


def acos(c):
    """``acos(c)`` in ``[0, pi]`` (rad) for CasADi scalars with ``-1 <= c <= 1``."""
    return atan2(ca.sqrt((1.0 - c) * (1.0 + c)), c)
