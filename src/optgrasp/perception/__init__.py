"""Perception: point clouds, the table plane, the objects on it and their poses."""

from optgrasp.perception.cloud import KINECT, Intrinsics, PointCloud, from_depth, load_cloud
from optgrasp.perception.objects import DetectedObject, detect_objects
from optgrasp.perception.plane import Plane, find_table
from optgrasp.perception.scene import Scene, perceive
from optgrasp.perception.synthetic import CATALOGUE, SceneObject, make_scene

__all__ = [
    "CATALOGUE", "DetectedObject", "Intrinsics", "KINECT", "Plane", "PointCloud", "Scene",
    "SceneObject", "detect_objects", "find_table", "from_depth", "load_cloud", "make_scene", "perceive",
]
