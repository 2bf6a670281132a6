"""Column-wise reductions of tall, thin arrays (N, k) with small k (plane coordinates, points).

numpy reduces an ``(N, 2)`` or ``(N, 3)`` array along its first axis one short
row at a time, tens of times slower than it reduces each column; these take
the columns one by one (a loop over the k columns, not over the points).
"""

from __future__ import annotations

import numpy as np


def col_min(a: np.ndarray) -> np.ndarray:
    """Minimum of each column of ``a`` (N, k), N >= 1."""
    return np.array([a[:, j].min() for j in range(a.shape[1])])


def col_max(a: np.ndarray) -> np.ndarray:
    """Maximum of each column of ``a`` (N, k), N >= 1."""
    return np.array([a[:, j].max() for j in range(a.shape[1])])


def col_ptp(a: np.ndarray) -> np.ndarray:
    """Range (maximum minus minimum) of each column of ``a`` (N, k), N >= 1."""
    return np.array([np.ptp(a[:, j]) for j in range(a.shape[1])])


def col_mean(a: np.ndarray) -> np.ndarray:
    """Mean of each column of ``a`` (N, k), N >= 1, in float64."""
    return np.array([a[:, j].mean(dtype=np.float64) for j in range(a.shape[1])])


def in_box(a: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Whether each row of ``a`` (N, k) lies in the box ``lo <= a <= hi`` (bounds included)."""
    out = (a[:, 0] >= lo[0]) & (a[:, 0] <= hi[0])
    for j in range(1, a.shape[1]):
        out &= (a[:, j] >= lo[j]) & (a[:, j] <= hi[j])
    return out


def take_rows(a: np.ndarray, sel: np.ndarray) -> np.ndarray:
    """The rows of ``a`` at the integer indices ``sel``, or where the boolean mask ``sel`` is
    set: ``a[sel]``, by ``np.take`` (several times quicker than fancy or mask indexing)."""
    if sel.dtype == bool:
        sel = np.flatnonzero(sel)
    return np.take(a, sel, axis=0)
