"""A serial chain as plain data: joint placements, axes and kinds.

Extracted once from a pinocchio model, it gives a vectorised numpy forward
kinematics (many configurations at once, for workspace sampling) and the
numbers a symbolic (CasADi) kinematics needs, with no pinocchio in the loop.
The tool pose is

    T(q) = P_0 @ J_0(q_0) @ P_1 @ J_1(q_1) ... @ P_{n-1} @ J_{n-1}(q_{n-1}) @ P_tip

where ``P_i`` are fixed placements (``P_0`` includes the base-frame change)
and ``J_i`` a rotation about (or translation along) the unit ``axes[i]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgrasp.errors import InvalidInput

REVOLUTE = "revolute"
PRISMATIC = "prismatic"


@dataclass(frozen=True)
class SerialChain:
    """Fixed placements ``(n + 1, 4, 4)``, unit axes ``(n, 3)`` and joint kinds."""

    placements: NDArray[np.float64]
    axes: NDArray[np.float64]
    kinds: tuple[str, ...]
    joint_names: tuple[str, ...]

    @property
    def n(self) -> int:
        return len(self.kinds)

    def fk(self, q: ArrayLike) -> NDArray[np.float64]:
        """Tool pose in the base frame for ``q`` of shape ``(..., n)``: ``(..., 4, 4)``."""
        q = np.asarray(q, dtype=float)
        if q.ndim == 0 or q.shape[-1] != self.n:
            raise InvalidInput(f"joint array must have {self.n} entries on its last axis, "
                               f"got shape {q.shape}")
        T = np.broadcast_to(self.placements[0], q.shape[:-1] + (4, 4))
        for i in range(self.n):
            T = T @ joint_motion(self.axes[i], self.kinds[i], q[..., i]) @ self.placements[i + 1]
        return T


def joint_motion(axis: NDArray[np.float64], kind: str, q: ArrayLike) -> NDArray[np.float64]:
    """Homogeneous motion of one joint for the values ``q`` (any shape): ``q.shape + (4, 4)``."""
    q = np.asarray(q, dtype=float)
    T = np.zeros(q.shape + (4, 4))
    T[..., 3, 3] = 1.0
    if kind == PRISMATIC:
        T[..., 0, 0] = T[..., 1, 1] = T[..., 2, 2] = 1.0
        T[..., :3, 3] = q[..., None] * axis
        return T
    # Rodrigues: R = I + sin(q) K + (1 - cos(q)) K^2
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s, c = np.sin(q)[..., None, None], np.cos(q)[..., None, None]
    T[..., :3, :3] = np.eye(3) + s * K + (1.0 - c) * (K @ K)
    return T


def chain_from_pinocchio(model, base_pose: NDArray[np.float64], tip_frame_id: int) -> SerialChain:
    """Extract the chain of a pinocchio ``model`` whose joints form one path to the tip.

    ``base_pose`` is the (constant) pose of the base frame in the model's world
    frame. Every joint must have one degree of freedom (revolute or prismatic).
    """
    placements = [np.linalg.inv(base_pose)]
    axes, kinds, names = [], [], []
    for j in range(1, model.njoints):
        jm = model.joints[j]
        if model.parents[j] != j - 1:
            raise InvalidInput(f"joint {model.names[j]!r} does not continue a serial chain")
        jd = jm.createData()
        jm.calc(jd, np.zeros(jm.nq))
        S = np.array(jd.S).reshape(6)
        placements[-1] = placements[-1] @ model.jointPlacements[j].homogeneous
        if np.linalg.norm(S[3:]) > 0.5:
            kinds.append(REVOLUTE)
            axes.append(S[3:] / np.linalg.norm(S[3:]))
        else:
            kinds.append(PRISMATIC)
            axes.append(S[:3] / np.linalg.norm(S[:3]))
        names.append(model.names[j])
        placements.append(np.eye(4))
    frame = model.frames[tip_frame_id]
    if frame.parentJoint != model.njoints - 1:
        raise InvalidInput(f"tip frame {frame.name!r} is not attached to the last joint")
    placements[-1] = frame.placement.homogeneous
    return SerialChain(np.array(placements), np.array(axes), tuple(kinds), tuple(names))
