"""Standard Denavit-Hartenberg chains and their forward kinematics in numpy.

Convention (the thesis' Table 4.5): the transform of row i is
``Rz(theta_i + offset_i) @ Tz(d_i) @ Tx(a_i) @ Rx(alpha_i)``, metres and
radians. Poses are expressed in the chain's base frame (DH frame 0); for
Justina that is the arm-base frame at the shoulder, see ``optgrasp.robot``.
Every function is vectorised: ``q`` may have any leading batch shape.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgrasp.errors import InvalidInput


@dataclass(frozen=True)
class DHRow:
    """One row of a standard DH table (metres, radians)."""

    d: float
    a: float
    alpha: float
    offset: float = 0.0


@dataclass(frozen=True)
class DHChain:
    """A serial chain of revolute joints described by a standard DH table.

    ``lower`` and ``upper`` are joint limits in radians. The tool point is the
    origin of the last DH frame.
    """

    rows: tuple[DHRow, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    name: str = "dh"

    def __post_init__(self) -> None:
        if not self.rows:
            raise InvalidInput("a DH chain needs at least one row")
        if len(self.lower) != len(self.rows) or len(self.upper) != len(self.rows):
            raise InvalidInput(
                f"DH chain {self.name!r}: {len(self.rows)} rows but "
                f"{len(self.lower)} lower and {len(self.upper)} upper limits"
            )

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.rows)

    @property
    def table(self) -> NDArray[np.float64]:
        """The table as an ``(n, 4)`` array of columns d, a, alpha, offset."""
        return np.array([(r.d, r.a, r.alpha, r.offset) for r in self.rows])

    def frames(self, q: ArrayLike) -> NDArray[np.float64]:
        """Poses of DH frames 0..n in frame 0: shape ``(..., n + 1, 4, 4)``."""
        q = _check_q(q, self.n)
        tab = self.table
        theta = q + tab[:, 3]
        links = dh_transforms(theta, tab[:, 0], tab[:, 1], tab[:, 2])
        out = np.empty(q.shape[:-1] + (self.n + 1, 4, 4))
        out[..., 0, :, :] = np.eye(4)
        acc = out[..., 0, :, :]
        for i in range(self.n):
            acc = acc @ links[..., i, :, :]
            out[..., i + 1, :, :] = acc
        return out

    def fk(self, q: ArrayLike) -> NDArray[np.float64]:
        """Pose of the last DH frame (the tool) in frame 0: shape ``(..., 4, 4)``."""
        q = _check_q(q, self.n)
        tab = self.table
        links = dh_transforms(q + tab[:, 3], tab[:, 0], tab[:, 1], tab[:, 2])
        acc = links[..., 0, :, :]
        for i in range(1, self.n):
            acc = acc @ links[..., i, :, :]
        return acc

    def random_configurations(self, n: int, rng: np.random.Generator) -> NDArray[np.float64]:
        """``n`` configurations drawn uniformly within the joint limits, shape ``(n, dof)``."""
        return rng.uniform(self.lower, self.upper, size=(n, self.n))


def dh_transforms(
    theta: ArrayLike, d: ArrayLike, a: ArrayLike, alpha: ArrayLike
) -> NDArray[np.float64]:
    """``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` elementwise, shape ``broadcast + (4, 4)``."""
    theta, d, a, alpha = np.broadcast_arrays(
        np.asarray(theta, float), np.asarray(d, float), np.asarray(a, float),
        np.asarray(alpha, float),
    )
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    T = np.zeros(theta.shape + (4, 4))
    T[..., 0, 0] = ct
    T[..., 0, 1] = -st * ca
    T[..., 0, 2] = st * sa
    T[..., 0, 3] = a * ct
    T[..., 1, 0] = st
    T[..., 1, 1] = ct * ca
    T[..., 1, 2] = -ct * sa
    T[..., 1, 3] = a * st
    T[..., 2, 1] = sa
    T[..., 2, 2] = ca
    T[..., 2, 3] = d
    T[..., 3, 3] = 1.0
    return T


def _check_q(q: ArrayLike, n: int) -> NDArray[np.float64]:
    try:
        arr = np.asarray(q, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"joint vector is not numeric: {q!r}") from exc
    if arr.ndim == 0 or arr.shape[-1] != n:
        raise InvalidInput(f"joint vector must have {n} entries (last axis), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInput(f"joint vector contains NaN or inf: {arr if arr.ndim == 1 else '...'}")
    return arr


_PI_2 = np.pi / 2

#: Justina's arm, the thesis' Table 4.5 (DH) and Table 4.6 (joint limits, rad).
JUSTINA_ARM = DHChain(
    rows=(
        DHRow(d=0.000, a=0.065, alpha=+_PI_2, offset=0.0),
        DHRow(d=0.000, a=0.000, alpha=+_PI_2, offset=+_PI_2),
        DHRow(d=0.275, a=0.000, alpha=-_PI_2, offset=-_PI_2),
        DHRow(d=0.000, a=0.000, alpha=+_PI_2, offset=0.0),
        DHRow(d=0.226, a=0.000, alpha=-_PI_2, offset=0.0),
        DHRow(d=0.000, a=0.000, alpha=+_PI_2, offset=0.0),
        DHRow(d=0.165, a=0.000, alpha=0.0, offset=0.0),
    ),
    lower=(-1.47, -0.21, -1.5707, -1.15, -1.5707, -1.35, -1.5707),
    upper=(1.47, 1.25, 1.5707, 2.15, 1.5707, 1.50, 1.5707),
    name="justina_arm",
)

#: Distance from the wrist centre (DH frame 5 origin) to the tool point, metres.
JUSTINA_WRIST_TO_TOOL = 0.165

#: Reflection through the x-z plane (y -> -y), used to mirror the right arm.
MIRROR_Y = np.diag([1.0, -1.0, 1.0, 1.0])


def mirror_pose(T: ArrayLike) -> NDArray[np.float64]:
    """Mirror image of a pose (or a batch) through the x-z plane: ``M T M``.

    The left arm is the mirror image of the right one: with the same joint
    angles its tool pose in its own arm-base frame is ``mirror_pose`` of the
    right arm's. The result is a proper rigid transform.
    """
    T = np.asarray(T, dtype=float)
    return MIRROR_Y @ T @ MIRROR_Y
