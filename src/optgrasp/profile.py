"""Robot profiles: what optgrasp knows of a robot beyond its URDF.

A profile says which IK the robot has (Justina's arm has the thesis' closed-form
solver), the posture it moves through on its way to a grasp, and which servo
map drives it. :func:`profile_of` is the one place that decides whether a robot
is Justina; every stage asks it instead of testing the robot itself.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

#: Justina's ready posture (rad): the hand raised in front of the chest, above table
#: height and behind the table's edge, approach forward. Moving there first from the
#: hanging rest posture lifts the hand over the edge instead of through it.
JUSTINA_READY = (-0.9, 0.2, 0.3, 2.0, 0.0, 0.5, 0.0)


@dataclass(frozen=True)
class RobotProfile:
    """``closed_form_ik``: the geometric decoupled solver applies; ``ready``: the
    posture (rad) a pick passes through before the pre-grasp, or None; ``servo_map``:
    the servo map's file name under ``models/``, or None."""

    name: str
    closed_form_ik: bool
    ready: tuple[float, ...] | None
    servo_map: str | None

    @property
    def default_ik(self) -> str:
        """The IK method used when none is named: closed form with the NLP as fallback
        where it exists, else the NLP."""
        return "auto" if self.closed_form_ik else "nlp"


JUSTINA = RobotProfile("justina", True, JUSTINA_READY, "justina_servos.toml")
GENERIC = RobotProfile("generic", False, None, None)


def profile_of(robot: Any) -> RobotProfile:
    """The profile of ``robot``: :data:`JUSTINA` for either of Justina's 7-DOF arms loaded
    from its model (``load_robot()``), :data:`GENERIC` for every other robot."""
    is_justina = (getattr(robot, "arm", None) in ("right", "left")
                  and getattr(robot, "nq", None) == 7 and getattr(robot, "dh", None) is not None)
    return JUSTINA if is_justina else GENERIC
