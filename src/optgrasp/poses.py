"""Checking 4x4 rigid transforms given by callers."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgrasp.errors import InvalidInput


def _fmt(arr: NDArray) -> str:
    return np.array2string(np.asarray(arr, dtype=float), precision=4, separator=", ",
                           max_line_width=200, threshold=40)


def check_pose(T: ArrayLike, name: str = "pose", tol: float = 1e-4) -> NDArray[np.float64]:
    """``T`` as a float 4x4 rigid transform: finite, last row [0, 0, 0, 1], rotation
    orthonormal within ``tol`` and not a reflection; raises :class:`InvalidInput`
    naming ``name`` and the bad value otherwise."""
    try:
        arr = np.array(T, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"{name} is not a numeric 4x4 pose: {T!r}") from exc
    if arr.shape != (4, 4):
        raise InvalidInput(f"{name} must be a 4x4 homogeneous transform, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInput(f"{name} contains NaN or inf: {_fmt(arr)}")
    if np.max(np.abs(arr[3] - (0.0, 0.0, 0.0, 1.0))) > tol:
        raise InvalidInput(f"{name} last row must be [0, 0, 0, 1], got {_fmt(arr[3])}")
    R = arr[:3, :3]
    ortho = float(np.max(np.abs(R.T @ R - np.eye(3))))
    if ortho > tol:
        raise InvalidInput(f"{name} rotation is not orthonormal (max |R^T R - I| = {ortho:.3g}): "
                           f"{_fmt(R)}")
    if np.linalg.det(R) < 0:
        raise InvalidInput(f"{name} rotation is a reflection (det < 0): {_fmt(R)}")
    return arr
