"""Clear the table: pick every object in turn and put it in a bin (or on a place region).

perceive -> choose the next object (the top of a stack first, then the least obstructed
and nearest) -> :func:`~optgrasp.pipeline.pick` it -> :func:`~optgrasp.grasp.place.plan_place`
-> carry, release (the gripper opens to the plan's width), withdraw -> perceive a new cloud,
until the table is empty or nothing left can be taken. Every object tried gets an
:class:`ObjectReport`; the whole run a :class:`ClearReport`. Base frame, metres, radians.

:mod:`~optgrasp.clear.loop` runs the rounds, :mod:`~optgrasp.clear.motions` plans and
executes the motions with the object in the hand.
"""

from optgrasp.clear.loop import (
    BIN_SETTINGS,
    JUSTINA_BIN,
    OBSTRUCTED,
    SAME_OBJECT,
    ClearOutcome,
    ClearReport,
    ClearState,
    ObjectReport,
    clear_table,
    on_table,
    pick_order,
)
from optgrasp.clear.motions import (
    ArmFault,
    carry_motion,
    execute_segments,
    put_back_motion,
    walls_hit,
)

__all__ = [
    "BIN_SETTINGS", "JUSTINA_BIN", "OBSTRUCTED", "SAME_OBJECT", "ArmFault", "ClearOutcome",
    "ClearReport", "ClearState", "ObjectReport", "carry_motion", "clear_table",
    "execute_segments", "on_table", "pick_order", "put_back_motion", "walls_hit",
]
