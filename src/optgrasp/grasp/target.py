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
#: Distance (m) from the camera assumed for an object whose distance is not known (ASSUMED:
#: the far end of the design's tabletop region seen from Justina's head at its default
#: tilt of 0.85 rad; table objects there are 0.76-0.85 m from the Kinect).
DEFAULT_CAMERA_DISTANCE = 0.85
#: Standard deviation of a perceived box's width per standard deviation of one depth
#: reading (ASSUMED sqrt(2), not measured: each of the two sides is fitted to the
#: outermost points, so each carries about one reading's error, independently).
WIDTH_SIGMA_PER_DEPTH_SIGMA = math.sqrt(2.0)


def kinect_depth_sigma(distance: float) -> float:
    """Standard deviation (m) of one Kinect (v1) depth reading at ``distance`` m.

    Nguyen, Izadi and Lovell (2012), "Modeling Kinect sensor noise for improved 3D
    reconstruction and tracking": axial noise sigma_z = 0.0012 + 0.0019 (z - 0.4)^2 m for
    0.4 m <= z (the model the synthetic scenes render with); Khoshelham and Elberink
    (2012), "Accuracy and resolution of Kinect depth data", likewise find the random error
    growing with the square of the distance (to about 4 cm at 5 m). Distances below
    0.4 m, the sensor's near limit, take the 0.4 m value.
    """
    if not (math.isfinite(distance) and distance > 0.0):
        raise InvalidInput(f"camera distance must be a finite length > 0 m, got {distance!r}")
    return 0.0012 + 0.0019 * max(float(distance) - 0.4, 0.0) ** 2


def width_sigma(distance: float | None) -> float:
    """Standard deviation (m) of a perceived box's width at ``distance`` m from the camera
    (None: :data:`DEFAULT_CAMERA_DISTANCE`), from :func:`kinect_depth_sigma` (ASSUMED
    scaling :data:`WIDTH_SIGMA_PER_DEPTH_SIGMA`)."""
    z = DEFAULT_CAMERA_DISTANCE if distance is None else distance
    return WIDTH_SIGMA_PER_DEPTH_SIGMA * kinect_depth_sigma(z)


@dataclass(frozen=True, eq=False)
class GraspTarget:
    """An object in the base frame (metres).

    ``frame``: 4x4 object frame (z = table normal, x = long side, origin = box
    centre); ``extents``: (length, width, height); ``shape``: "box" or
    "cylinder" (``radius`` > 0); ``table_normal``/``table_offset``: the plane
    ``n . p + d = 0`` (normal up); ``centre_height``: the box centre's height
    above that plane; ``centroid``: mean of the object's points; ``width_sigma``:
    standard deviation (m) of the box's width (:func:`width_sigma`) at
    ``camera_distance`` (m; None when not known, then at :data:`DEFAULT_CAMERA_DISTANCE`).
    """

    frame: NDArray[np.float64]
    extents: NDArray[np.float64]
    shape: str
    radius: float
    table_normal: NDArray[np.float64]
    table_offset: float
    centre_height: float
    centroid: NDArray[np.float64]
    width_sigma: float = width_sigma(None)
    camera_distance: float | None = None

    @property
    def tall(self) -> bool:
        """True when the object is higher than its footprint is wide."""
        return bool(self.extents[2] > self.extents[1])

    def corners(self) -> NDArray[np.float64]:
        """The 8 corners (base frame, (8, 3)) of the object's box."""
        signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
        local = signs * (self.extents / 2)
        return local @ self.frame[:3, :3].T + self.frame[:3, 3]


def grasp_target(obj, scene=None, camera_pose=None, min_points: int = MIN_POINTS, *,
                 camera_position=None) -> GraspTarget:
    """The object ``obj`` as a :class:`GraspTarget` in the base frame.

    ``scene`` (a ``Scene``) gives the table plane; a scene in the camera frame
    needs ``camera_pose`` (4x4 pose of the camera optical frame in the base
    frame). Without a scene, ``camera_pose`` says that ``obj`` is in the
    camera frame. The object's distance from the camera, which sets the target's
    ``width_sigma``, is that of its centroid from the camera frame's origin, or from
    ``camera_position`` (base frame, m) for a base-frame object. Raises
    :class:`InvalidInput` for too few points, non-positive or NaN extents, a NaN or
    non-rigid frame, or a frame mix-up.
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
    distance = _camera_distance(centroid, camera_pose, camera_position)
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
                       centre_height, centroid, width_sigma(distance), distance)


def _camera_distance(centroid: NDArray, camera_pose, camera_position) -> float | None:
    """Distance (m) of ``centroid`` (camera frame when ``camera_pose`` is given, else base
    frame) from the camera, or None when the camera's place is not known."""
    if camera_pose is not None and camera_position is not None:
        raise InvalidInput("pass camera_pose (a camera-frame object) or camera_position (a "
                           "base-frame object), not both")
    if camera_pose is not None:
        return float(np.linalg.norm(centroid))
    if camera_position is None:
        return None
    c = np.asarray(camera_position, dtype=float)
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise InvalidInput(f"camera_position must be 3 finite coordinates (m), got "
                           f"{np.asarray(camera_position).tolist()}")
    return float(np.linalg.norm(centroid - c))


def box_target(frame, extents, shape: str = "box", table_height: float | None = None,
               camera_distance: float | None = None) -> GraspTarget:
    """A target straight from a pose and a size (ground truth, base frame, metres); the table
    is horizontal at ``table_height`` (default: under the object's bottom face); the width's
    uncertainty is that of a box seen from ``camera_distance`` m (None: not known)."""
    frame = check_pose(frame, "object frame")
    ext = np.asarray(extents, dtype=float)
    if ext.shape != (3,) or not np.all(np.isfinite(ext)) or np.any(ext <= 0):
        raise InvalidInput(f"object extents must be three positive lengths (m), got {extents!r}")
    if shape not in ("box", "cylinder"):
        raise InvalidInput(f"object shape must be 'box' or 'cylinder', got {shape!r}")
    normal = np.array([0.0, 0.0, 1.0])
    z0 = frame[2, 3] - 0.5 * ext[2] if table_height is None else float(table_height)
    return GraspTarget(frame, ext, shape, 0.25 * float(ext[0] + ext[1]) if shape == "cylinder"
                       else 0.0, normal, -z0, float(frame[2, 3] - z0), frame[:3, 3].copy(),
                       width_sigma(camera_distance), camera_distance)
