"""Forward kinematics of a :class:`~optgrasp.chain.SerialChain` as a CasADi SX expression.

The pip build of pinocchio has no ``pinocchio.casadi``, so the tool pose
``T(q) = P_0 J_0(q_0) P_1 ... J_{n-1}(q_{n-1}) P_n`` is written out from the
chain's fixed placements and joint axes (base frame, metres and radians).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from optgrasp.chain import PRISMATIC, SerialChain


def _const(M: np.ndarray) -> ca.SX:
    M = np.where(np.abs(M) < 1e-15, 0.0, M)   # exact zeros keep the expression sparse
    return ca.SX(ca.DM(M))


def joint_motion_sx(axis: np.ndarray, kind: str, q: ca.SX) -> ca.SX:
    """4x4 motion of one joint about (revolute) or along (prismatic) the unit ``axis``."""
    T = ca.SX.eye(4)
    if kind == PRISMATIC:
        for i in range(3):
            if axis[i] != 0.0:
                T[i, 3] = q * float(axis[i])
        return T
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    K2 = K @ K
    s, c = ca.sin(q), ca.cos(q)
    for i in range(3):
        for j in range(3):
            val = (1.0 if i == j else 0.0)
            expr = val
            if abs(K[i, j]) > 1e-15:
                expr = expr + s * float(K[i, j])
            if abs(K2[i, j]) > 1e-15:
                expr = expr + (1 - c) * float(K2[i, j])
            T[i, j] = expr
    return T


def fk_sx(chain: SerialChain, q: ca.SX) -> ca.SX:
    """Tool pose (4x4 SX) in the base frame for the symbolic joint vector ``q`` (n x 1)."""
    T = _const(chain.placements[0])
    for i in range(chain.n):
        T = ca.mtimes(T, joint_motion_sx(chain.axes[i], chain.kinds[i], q[i]))
        T = ca.mtimes(T, _const(chain.placements[i + 1]))
    return T


def fk_function(chain: SerialChain, name: str = "fk") -> ca.Function:
    """CasADi function ``q -> T`` (4x4 tool pose in the base frame)."""
    q = ca.SX.sym("q", chain.n)
    return ca.Function(name, [q], [fk_sx(chain, q)], ["q"], ["T"])
