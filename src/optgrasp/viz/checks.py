"""Input checks of the viewer; each error names the value it rejects."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from optgrasp.errors import InvalidInput


def _fmt(arr: np.ndarray) -> str:
    return np.array2string(np.asarray(arr, dtype=float), precision=4, separator=", ",
                           max_line_width=200, threshold=40)


def pose(value: Any, name: str) -> NDArray[np.float64]:
    """``value`` as a finite 4x4 rigid transform (rotation orthonormal, last row 0 0 0 1)."""
    try:
        T = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"{name} is not a numeric 4x4 pose: {value!r}") from exc
    if T.shape != (4, 4):
        raise InvalidInput(f"{name} must be a 4x4 pose, got shape {T.shape}")
    if not np.all(np.isfinite(T)):
        raise InvalidInput(f"{name} contains NaN or inf: {_fmt(T)}")
    R = T[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-4) or np.linalg.det(R) <= 0:
        raise InvalidInput(f"{name} has a rotation block that is not a rotation matrix: {_fmt(R)}")
    if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0]):
        raise InvalidInput(f"{name} last row must be [0, 0, 0, 1], got {_fmt(T[3])}")
    return T


def vector(value: Any, name: str, size: int | None = None) -> NDArray[np.float64]:
    """``value`` as a finite 1-D float array (of ``size`` entries when given)."""
    try:
        v = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"{name} is not a numeric vector: {value!r}") from exc
    if size is not None and v.size != size:
        raise InvalidInput(f"{name} must have {size} entries, got {v.size}: {_fmt(v)}")
    if not np.all(np.isfinite(v)):
        raise InvalidInput(f"{name} contains NaN or inf: {_fmt(v)}")
    return v


def positive(value: Any, name: str) -> float:
    """``value`` as a finite number > 0."""
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"{name} must be a positive number, got {value!r}") from exc
    if not (np.isfinite(x) and x > 0):
        raise InvalidInput(f"{name} must be a positive number, got {value!r}")
    return x


def count(value: Any, name: str) -> int:
    """``value`` as an integer >= 1."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InvalidInput(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)
