"""The shapes of the arguments the stages accept from each other (``typing.Protocol``).

A stage takes anything with these attributes (a perceived object, a test's box, a
grasp plan or a candidate), so the layers need not import each other's classes.
Frames and units are those of the attributes' owners: poses 4x4 in the base frame,
metres, radians.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable


@runtime_checkable
class BoxLike(Protocol):
    """A box: ``frame`` (4x4 pose of its centre) and full ``extents`` (m)."""

    frame: Any
    extents: Any


@runtime_checkable
class PlaneLike(Protocol):
    """A plane ``normal . p + offset = 0`` (unit normal)."""

    normal: Any
    offset: float


@runtime_checkable
class GraspLike(Protocol):
    """What a motion needs of a grasp: its configurations (rad) and whether it exists."""

    q_pregrasp: Any
    q: Any
    q_lift: Any
    success: bool


@runtime_checkable
class RobotLike(Protocol):
    """An arm: joint count, limits (rad), names, its kinematic chain and forward
    kinematics (tool pose, 4x4, base frame)."""

    nq: int
    lower: Any
    upper: Any
    joint_names: tuple[str, ...]
    chain: Any

    def fk(self, q: Any) -> Any: ...

    def check_q(self, q: Any, name: str = "q") -> Any: ...
