"""Collision geometry both the grasp planner and the motion checks use.

The arm's collision primitives from the URDF, obstacles (table planes, boxes),
and clearances between them, in the robot's base frame (metres).
"""

from optgrasp.collision.geometry import (
    ArmGeometry,
    BoxObstacle,
    HalfSpace,
    Obstacle,
    Shape,
    arm_geometry,
    table_margins,
)

__all__ = ["ArmGeometry", "BoxObstacle", "HalfSpace", "Obstacle", "Shape", "arm_geometry",
           "table_margins"]
