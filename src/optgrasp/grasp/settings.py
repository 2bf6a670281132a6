"""The grasp planner's settings: the cost weights and the planner's bounds and tolerances."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from optgrasp.collision.geometry import ARM_TABLE_MARGIN
from optgrasp.collision.obstacles import OBSTACLE_MARGIN
from optgrasp.errors import InvalidInput
from optgrasp.grasp import candidates as cand
from optgrasp.grasp.gripper import JUSTINA_GRIPPER, Gripper
from optgrasp.grasp.sqp_step import STEPS
from optgrasp.ik.cost import CostWeights

#: the cost terms of the planner's objective, in order
TERMS = ("joint", "travel", "approach", "limits", "centring", "gravity", "clearance")


@dataclass(frozen=True)
class GraspWeights:
    """Weights of the grasp objective (see the module docstring).

    ``joint`` is the thesis' cost (alpha, per-joint weights, reference
    posture); the others are plain factors (1/rad^2 for travel and approach).
    """

    joint: CostWeights = field(default_factory=CostWeights)
    travel: float = 0.1
    approach: float = 0.3
    limits: float = 0.02
    centring: float = 0.02
    gravity: float = 0.05
    clearance: float = 0.05

    def __post_init__(self) -> None:
        if not isinstance(self.joint, CostWeights):
            raise InvalidInput(f"GraspWeights.joint must be a CostWeights, got {self.joint!r}")
        for name in TERMS[1:]:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v < 0:
                raise InvalidInput(f"GraspWeights.{name} must be a finite number >= 0, got {v!r}")
            object.__setattr__(self, name, float(v))


@dataclass(frozen=True)
class PlannerSettings:
    """Settings of :func:`plan_grasp` (metres and radians).

    ``families`` to try; ``object_margin``: allowance (m) for an uncertain
    object box along the approach, added to the palm's clearance (ASSUMED
    0.01; Kinect boxes of long thin objects on edge can come out 3 cm short,
    but a larger margin loses more grasps than it saves on the benchmark);
    ``max_tilt`` of the approach; ``yaw_tolerance`` about a box's symmetry;
    ``cylinder_sectors``; ``pregrasp_distance`` backed off along the approach,
    lengthened for deep grasps so that the fingertips stay ``pregrasp_clearance``
    short of the object (the trajectory check keeps 10 mm); ``lift_height`` along
    the table normal, or ``min_lift_height`` when no grasp can lift that high (a tall
    object near the top of the workspace); ``max_posture_change``: largest joint
    change (rad) from the grasp to the pre-grasp or lift configuration;
    ``arm_table_margin``: every collision shape of the arm but the fingers (wrist
    servos, forearm) keeps this height (m) above the table at the grasp, pre-grasp
    and lift, the margin the trajectory check applies
    (:class:`~optgrasp.motion.settings.MotionSettings`; the fingers keep its
    ``table_margin``); ``obstacle_margin``: the open fingers, the palm and every arm
    shape keep this clearance (m) to the other objects and unexplained points
    (:mod:`optgrasp.collision.obstacles`) on the joint-space line from the pre-grasp
    to the grasp (the arm also at the lift), checked on configurations where no point
    moves more than ``obstacle_step`` (m), half of which is added to the margin;
    ``starts_per_family``: most variants refined per family, cheapest warm start
    first, stopping at the first feasible one unless ``refine_all`` (then every
    one is refined and becomes an alternative); ``max_iter`` of the SQP;
    ``position_tolerance`` and ``orientation_tolerance`` of the grasp pose (1 mm
    and 0.3 deg, well inside the error of a Kinect-perceived box; the plan's pose
    is where its configuration puts the hand);
    ``offset_position_tolerance`` and ``offset_orientation_tolerance`` of the
    pre-grasp and lift poses, which only route the hand (their plan poses are
    where the configurations put the hand, and are checked there); ``compile``
    the NLP to C; ``qp_solver``: the SQP's inner-QP solver
    (:data:`optgrasp.grasp.sqp_step.STEPS`: "daqp", "proxqp", or the "active_set"
    baseline).
    """

    families: tuple[str, ...] = cand.FAMILIES
    object_margin: float = 0.01
    max_tilt: float = math.radians(30.0)
    yaw_tolerance: float = 0.15
    cylinder_sectors: int = 6
    pregrasp_distance: float = 0.08
    pregrasp_clearance: float = 0.02
    lift_height: float = 0.10
    min_lift_height: float = 0.08
    max_posture_change: float = 1.2
    arm_table_margin: float = ARM_TABLE_MARGIN
    obstacle_margin: float = OBSTACLE_MARGIN
    obstacle_step: float = 0.005
    starts_per_family: int = 3
    refine_all: bool = False
    max_iter: int = 30
    position_tolerance: float = 1e-3
    orientation_tolerance: float = 5e-3
    offset_position_tolerance: float = 0.01
    offset_orientation_tolerance: float = math.radians(3.0)
    compile: bool = True
    qp_solver: str = "daqp"

    def backoff(self, variant: cand.Variant) -> float:
        """Pre-grasp distance (m) of ``variant``: ``pregrasp_distance``, or longer when its
        fingertips would otherwise stop within ``pregrasp_clearance`` of the object."""
        return variant.backoff(self.pregrasp_distance, self.pregrasp_clearance)

    def __post_init__(self) -> None:
        fam = tuple(self.families) if not isinstance(self.families, str) else (self.families,)
        for f in fam:
            if f not in cand.FAMILIES:
                raise InvalidInput(f"unknown grasp family {f!r}; choose from {cand.FAMILIES}")
        if not fam:
            raise InvalidInput("PlannerSettings.families must name at least one family")
        object.__setattr__(self, "families", fam)
        if not (isinstance(self.object_margin, (int, float)) and
                math.isfinite(self.object_margin) and self.object_margin >= 0):
            raise InvalidInput(f"PlannerSettings.object_margin must be a finite length >= 0 m, "
                               f"got {self.object_margin!r}")
        for name in ("pregrasp_distance", "pregrasp_clearance", "lift_height", "min_lift_height",
                     "max_posture_change", "arm_table_margin", "obstacle_step",
                     "position_tolerance", "orientation_tolerance", "offset_position_tolerance",
                     "offset_orientation_tolerance"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InvalidInput(f"PlannerSettings.{name} must be a finite number > 0, "
                                   f"got {v!r}")
        om = self.obstacle_margin
        if isinstance(om, bool) or not isinstance(om, (int, float)) or not math.isfinite(om) \
                or om < 0:
            raise InvalidInput(f"PlannerSettings.obstacle_margin must be a finite length >= 0 m, "
                               f"got {om!r}")
        if self.qp_solver not in STEPS:
            raise InvalidInput(f"PlannerSettings.qp_solver must be one of {sorted(STEPS)}, "
                               f"got {self.qp_solver!r}")
        if self.min_lift_height > self.lift_height:
            raise InvalidInput(f"PlannerSettings.min_lift_height {self.min_lift_height!r} m must "
                               f"not exceed lift_height {self.lift_height!r} m")
        for name, lo in (("starts_per_family", 1), ("max_iter", 1), ("cylinder_sectors", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or v < lo:
                raise InvalidInput(f"PlannerSettings.{name} must be an integer >= {lo}, got {v!r}")
        if not (math.isfinite(self.max_tilt) and 0 <= self.max_tilt < math.pi / 2):
            raise InvalidInput(f"PlannerSettings.max_tilt must be in [0, pi/2) rad, "
                               f"got {self.max_tilt!r}")
        if not (math.isfinite(self.yaw_tolerance) and 0 <= self.yaw_tolerance <= math.pi / 4):
            raise InvalidInput(f"PlannerSettings.yaw_tolerance must be in [0, pi/4] rad, "
                               f"got {self.yaw_tolerance!r}")


def check_inputs(robot, gripper, weights, settings, q_current):
    """The planner's inputs checked, with their defaults: (gripper, weights, settings,
    q_current); InvalidInput naming a bad one."""
    if not hasattr(robot, "chain") or not hasattr(robot, "fk"):
        raise InvalidInput(f"robot must be a Robot from load_robot(), got {type(robot).__name__}")
    gripper = JUSTINA_GRIPPER if gripper is None else gripper
    if not isinstance(gripper, Gripper):
        raise InvalidInput(f"gripper must be a Gripper, got {type(gripper).__name__}")
    weights = GraspWeights() if weights is None else weights
    if not isinstance(weights, GraspWeights):
        raise InvalidInput(f"weights must be a GraspWeights, got {type(weights).__name__}")
    settings = PlannerSettings() if settings is None else settings
    if not isinstance(settings, PlannerSettings):
        raise InvalidInput(f"settings must be a PlannerSettings, got {type(settings).__name__}")
    if q_current is not None:
        q_current = robot.check_q(q_current, "q_current")
        if not robot.within_limits(q_current, tol=1e-9):
            raise InvalidInput(f"q_current is outside the joint limits: {q_current.tolist()}")
    return gripper, weights, settings, q_current
