"""Collision geometry both the grasp planner and the motion checks use.

The arm's collision primitives from the URDF, obstacles (table planes, boxes,
the scene's other objects and unexplained points), and clearances between
them, in the robot's base frame (metres).
"""

from optgrasp.collision.checker import ArmChecker
from optgrasp.collision.geometry import (
    ArmGeometry,
    BoxObstacle,
    HalfSpace,
    Obstacle,
    Shape,
    arm_geometry,
    table_margins,
)
from optgrasp.collision.obstacles import Obstacles, PointObstacle, scene_obstacles, voxelise

__all__ = ["ArmChecker", "ArmGeometry", "BoxObstacle", "HalfSpace", "Obstacle", "Obstacles",
           "PointObstacle", "Shape", "arm_geometry", "scene_obstacles", "table_margins",
           "voxelise"]
