"""The object to grasp as the planner sees it: a box (or upright cylinder) on a table plane.

:func:`grasp_target` checks a perceived object (``DetectedObject`` or anything
with ``frame``, ``extents``, ``points``, ``shape``, ``radius``, ``centroid``)
and expresses it in the robot's base frame, with the table plane from the
scene, or, without a scene, the plane under the object's bottom face.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from optgrasp.errors import InvalidInput
from optgrasp.perception.cloud import check_pose

#: Fewest object points the planner accepts.
MIN_POINTS = 20
#: Largest angle (rad) between an object frame's z axis and the base z axis accepted
#: without a scene (a camera-frame object is tilted far more than this).
MAX_UP_TILT = math.radians(15.0)


@dataclass(frozen=True, eq=False)
class GraspTarget:
    """An object in the base frame (metres).

    ``frame``: 4x4 object frame (z = table normal, x = long side, origin = box
    centre); ``extents``: (length, width, height); ``shape``: "box" or
    "cylinder" (``radius`` > 0); ``table_normal``/``table_offset``: the plane
    ``n . p + d = 0`` (normal up); ``centre_height``: the box centre's height
    above that plane; ``centroid``: mean of the object's points.
    """

    frame: NDArray[np.float64]
    extents: NDArray[np.float64]
    shape: str
    radius: float
    table_normal: NDArray[np.float64]
    table_offset: float
    centre_height: float
    centroid: NDArray[np.float64]

    @property
    def tall(self) -> bool:
        """True when the object is higher than its footprint is wide."""
        return bool(self.extents[2] > self.extents[1])

    def corners(self) -> NDArray[np.float64]:
        """The 8 corners (base frame, (8, 3)) of the object's box."""
        signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
        local = signs * (self.extents / 2)
        return local @ self.frame[:3, :3].T + self.frame[:3, 3]


def grasp_target(obj, scene=None, camera_pose=None, min_points: int = MIN_POINTS) -> GraspTarget:
    """The object ``obj`` as a :class:`GraspTarget` in the base frame.

    ``scene`` (a ``Scene``) gives the table plane; a scene in the camera frame
    needs ``camera_pose`` (4x4 pose of the camera optical frame in the base
    frame). Without a scene, ``camera_pose`` says that ``obj`` is in the
    camera frame. Raises :class:`InvalidInput` for too few points, non-positive
    or NaN extents, a NaN or non-rigid frame, or a frame mix-up.
    """
    for attr in ("frame", "extents", "points"):
        if not hasattr(obj, attr):
            raise InvalidInput(f"object must have .{attr} (a DetectedObject), got "
                               f"{type(obj).__name__}")
    pts = np.asarray(obj.points)
    n_pts = int(pts.shape[0]) if pts.ndim == 2 else 0
    if n_pts < min_points:
        raise InvalidInput(f"object has too few points: {n_pts} (need at least {min_points})")
    raw = np.asarray(obj.frame, dtype=float)
    if raw.shape == (4, 4) and not np.all(np.isfinite(raw)):
        raise InvalidInput(f"object frame contains NaN or inf: {raw.tolist()}")
    frame = check_pose(raw, "object frame")
    ext = np.asarray(obj.extents, dtype=float)
    if ext.shape != (3,) or not np.all(np.isfinite(ext)) or np.any(ext <= 0):
        raise InvalidInput(f"object extents must be three positive lengths (m), got "
                           f"{np.asarray(obj.extents).tolist()}")
    shape = str(getattr(obj, "shape", "box"))
    if shape not in ("box", "cylinder"):
        raise InvalidInput(f"object shape must be 'box' or 'cylinder', got {shape!r}")
    radius = float(getattr(obj, "radius", 0.0) or 0.0)
    if shape == "cylinder" and not (math.isfinite(radius) and radius > 0):
        radius = 0.25 * float(ext[0] + ext[1])
    centroid = np.asarray(getattr(obj, "centroid", frame[:3, 3]), dtype=float)

    plane = getattr(scene, "plane", None) if scene is not None else None
    scene_frame = getattr(scene, "frame", "base") if scene is not None else None
    if scene_frame == "camera" and camera_pose is None:
        raise InvalidInput("the scene is in the camera frame: pass camera_pose (4x4 pose of the "
                           "camera optical frame in the base frame) to plan in the base frame")
    if scene_frame == "base" and camera_pose is not None:
        raise InvalidInput("the scene is already in the base frame; camera_pose must be None")
    if scene_frame not in (None, "base", "camera"):
        raise InvalidInput(f"scene.frame must be 'base' or 'camera', got {scene_frame!r}")
    if camera_pose is not None:
        T = check_pose(camera_pose, "camera_pose")
        frame = T @ frame
        centroid = T[:3, :3] @ centroid + T[:3, 3]
    elif scene is None and math.acos(min(1.0, abs(float(frame[2, 2])))) > MAX_UP_TILT:
        raise InvalidInput(f"object frame z axis {frame[:3, 2].round(3).tolist()} is not up in "
                           "the base frame: is the object in the camera frame? pass camera_pose")
    if plane is not None:
        normal = np.asarray(plane.normal, dtype=float)
        offset = float(plane.offset)
        if camera_pose is not None:
            normal = T[:3, :3] @ normal
            offset = offset - float(normal @ T[:3, 3])
    else:
        normal = frame[:3, 2].copy()
        offset = -float(normal @ (frame[:3, 3] - 0.5 * ext[2] * normal))
    if not (np.all(np.isfinite(normal)) and math.isfinite(offset)):
        raise InvalidInput(f"table plane is not finite: normal {normal.tolist()}, offset {offset}")
    normal = normal / np.linalg.norm(normal)
    centre_height = float(normal @ frame[:3, 3] + offset)
    return GraspTarget(frame, ext, shape, radius if shape == "cylinder" else 0.0, normal, offset,
                       centre_height, centroid)


def box_target(frame, extents, shape: str = "box", table_height: float | None = None
               ) -> GraspTarget:
    """A target straight from a pose and a size (ground truth, base frame, metres); the table
    is horizontal at ``table_height`` (default: under the object's bottom face)."""
    frame = check_pose(frame, "object frame")
    ext = np.asarray(extents, dtype=float)
    if ext.shape != (3,) or not np.all(np.isfinite(ext)) or np.any(ext <= 0):
        raise InvalidInput(f"object extents must be three positive lengths (m), got {extents!r}")
    if shape not in ("box", "cylinder"):
        raise InvalidInput(f"object shape must be 'box' or 'cylinder', got {shape!r}")
    normal = np.array([0.0, 0.0, 1.0])
    z0 = frame[2, 3] - 0.5 * ext[2] if table_height is None else float(table_height)
    return GraspTarget(frame, ext, shape, 0.25 * float(ext[0] + ext[1]) if shape == "cylinder"
                       else 0.0, normal, -z0, float(frame[2, 3] - z0), frame[:3, 3].copy())
