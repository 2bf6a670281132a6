"""Motion: jerk-limited pick trajectories (ruckig) and their collision checks."""

from optgrasp.motion.segments import Clearance, GripperCommand, Segment, Trajectory
from optgrasp.motion.settings import MotionLimits, MotionSettings
from optgrasp.motion.trajectory import Waypoint, plan_motion

__all__ = ["Clearance", "GripperCommand", "MotionLimits", "MotionSettings", "Segment",
           "Trajectory", "Waypoint", "plan_motion"]
