"""4x4 rigid transforms: checking those given by callers, and the one pose error.

Every solver, check and benchmark measures how far a pose is from a target with
:func:`pose_error` (or its norms, :func:`pose_errors` and :func:`pose_errors_batch`):
the translation and pinocchio's rotation logarithm that take the pose onto the target.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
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


def pose_error(T: NDArray[np.float64], target: NDArray[np.float64]) -> NDArray[np.float64]:
    """6-vector taking pose ``T`` onto ``target`` (both 4x4, same frame), in that frame's
    axes: translation ``p_target - p`` (m), then ``log3(R_target R^T)`` (rotation vector,
    rad)."""
    e = np.empty(6)
    e[:3] = target[:3, 3] - T[:3, 3]
    e[3:] = pin.log3(target[:3, :3] @ T[:3, :3].T)
    return e


def rotation_angle(Ra: NDArray[np.float64], Rb: NDArray[np.float64]) -> float:
    """Angle (rad) of the rotation ``Ra^T Rb``, the norm of its logarithm; accurate near
    zero (from the skew part, not the trace alone)."""
    E = Ra.T @ Rb
    s = 0.5 * math.sqrt((E[2, 1] - E[1, 2]) ** 2 + (E[0, 2] - E[2, 0]) ** 2
                        + (E[1, 0] - E[0, 1]) ** 2)
    c = 0.5 * (E[0, 0] + E[1, 1] + E[2, 2] - 1.0)
    return math.atan2(s, c)


def pose_errors(T: NDArray[np.float64], target: NDArray[np.float64]) -> tuple[float, float]:
    """The norms of :func:`pose_error`: (position error in m, orientation error in rad).

    The same formulas as :func:`rotation_angle`, on Python floats (a 4x4 pair is too small
    for numpy to pay off)."""
    (a0, a1, a2, ax), (a3, a4, a5, ay), (a6, a7, a8, az), _ = T.tolist()
    (b0, b1, b2, bx), (b3, b4, b5, by), (b6, b7, b8, bz), _ = target.tolist()
    pe = math.sqrt((ax - bx) ** 2 + (ay - by) ** 2 + (az - bz) ** 2)
    # E = Ra^T Rb, E[k][l] = sum_m Ra[m][k] Rb[m][l]: its skew part and trace
    e01, e10 = a0 * b1 + a3 * b4 + a6 * b7, a1 * b0 + a4 * b3 + a7 * b6
    e02, e20 = a0 * b2 + a3 * b5 + a6 * b8, a2 * b0 + a5 * b3 + a8 * b6
    e12, e21 = a1 * b2 + a4 * b5 + a7 * b8, a2 * b1 + a5 * b4 + a8 * b7
    trace = a0 * b0 + a3 * b3 + a6 * b6 + a1 * b1 + a4 * b4 + a7 * b7 + a2 * b2 + a5 * b5 \
        + a8 * b8
    s = 0.5 * math.sqrt((e21 - e12) ** 2 + (e02 - e20) ** 2 + (e10 - e01) ** 2)
    return pe, math.atan2(s, 0.5 * (trace - 1.0))


def pose_errors_batch(T: NDArray[np.float64], targets: NDArray[np.float64]):
    """:func:`pose_errors` of two pose stacks ``(N, 4, 4)``: two arrays ``(N,)``."""
    d = T[:, :3, 3] - targets[:, :3, 3]
    E = np.swapaxes(T[:, :3, :3], 1, 2) @ targets[:, :3, :3]
    s = 0.5 * np.sqrt((E[:, 2, 1] - E[:, 1, 2]) ** 2 + (E[:, 0, 2] - E[:, 2, 0]) ** 2
                      + (E[:, 1, 0] - E[:, 0, 1]) ** 2)
    c = 0.5 * (E[:, 0, 0] + E[:, 1, 1] + E[:, 2, 2] - 1.0)
    return np.sqrt(np.einsum("ij,ij->i", d, d)), np.arctan2(s, c)
