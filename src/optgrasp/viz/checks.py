"""Input checks of the viewer; each error names the value it rejects."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from optgrasp.errors import InvalidInput
from optgrasp.poses import check_pose as pose  # noqa: F401  (checks.pose, as the viewer calls it)


def _fmt(arr: np.ndarray) -> str:
    return np.array2string(np.asarray(arr, dtype=float), precision=4, separator=", ",
                           max_line_width=200, threshold=40)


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
