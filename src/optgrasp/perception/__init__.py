"""Perception: point clouds, the table plane, the objects on it and their poses, multi-view
fusion."""

from optgrasp.perception.cloud import (
    KINECT,
    Intrinsics,
    PointCloud,
    from_depth,
    load_cloud,
    save_npz,
)
from optgrasp.perception.fusion import FusedViews, FusionSettings, fuse_views
from optgrasp.perception.objects import DetectedObject, detect_objects
from optgrasp.perception.plane import Plane, find_table
from optgrasp.perception.scene import Scene, perceive
from optgrasp.perception.synthetic import CATALOGUE, SceneObject, make_scene, place
from optgrasp.perception.table import TablePrior, robot_table_prior

__all__ = [
    "CATALOGUE",
    "KINECT",
    "DetectedObject",
    "FusedViews",
    "FusionSettings",
    "Intrinsics",
    "Plane",
    "PointCloud",
    "Scene",
    "SceneObject",
    "TablePrior",
    "detect_objects",
    "find_table",
    "from_depth",
    "fuse_views",
    "load_cloud",
    "make_scene",
    "perceive",
    "place",
    "robot_table_prior",
    "save_npz",
]
