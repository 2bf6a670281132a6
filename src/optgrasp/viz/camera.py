"""The viewer's default camera, set through meshcat's own ``/Cameras/default`` path.

meshcat's camera sits at ``/Cameras/default/rotated/<object>`` below a node
rotated +90 deg about x (three.js cameras are y-up, the scene is z-up). Its
orbit controls always look at (and turn about) the world origin, and meshcat
0.3.2 has no command to move that target, so the scene is moved instead: the
viewer's root node is translated by ``-target`` and the camera is placed at
``eye - target``. Points in metres, viewer frame (z up).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgrasp.errors import InvalidInput
from optgrasp.viz import checks

#: meshcat's default camera: vertical field of view (deg).
FOV_DEG = 75.0
#: Default viewing direction, target -> eye: to the robot's right, in front, above.
VIEW_DIRECTION = np.array([0.6, -1.0, 0.7])
#: Added to the radius of the points kept in view (m).
PAD = 0.1
BACKGROUND_TOP = (0.93, 0.94, 0.96)
BACKGROUND_BOTTOM = (0.70, 0.73, 0.78)


def set_camera(vis: Any, root: Any, target: ArrayLike, eye: ArrayLike) -> None:
    """Aim meshcat's default camera from ``eye`` at ``target``; ``vis`` is the top
    visualizer, ``root`` the node holding the whole scene (it gets translated)."""
    target = checks.vector(target, "camera target", 3)
    eye = checks.vector(eye, "camera eye", 3)
    d = eye - target
    if np.linalg.norm(d) < 1e-6:
        raise InvalidInput(f"camera eye {eye.tolist()} coincides with the target")
    T = np.eye(4)
    T[:3, 3] = -target
    root.set_transform(T)
    vis["/Cameras/default/rotated/<object>"].set_property("position", [d[0], d[2], -d[1]])


def fit_camera(points: ArrayLike, direction: ArrayLike = VIEW_DIRECTION,
               margin: float = 0.85) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(target, eye)`` that keep ``points`` (N, 3) in view, looking along ``-direction``."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if pts.shape[0] == 0:
        return np.zeros(3), np.asarray(VIEW_DIRECTION, dtype=float) * 2.0
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    target = (lo + hi) / 2
    # the points are body origins and box corners: pad for the bodies around them
    radius = float(np.linalg.norm(pts - target, axis=1).max()) + PAD
    u = checks.vector(direction, "camera direction", 3)
    u = u / np.linalg.norm(u)
    distance = margin * radius / np.sin(np.radians(FOV_DEG) / 2)
    return target, target + distance * u


def set_background(vis: Any, top: tuple[float, float, float] = BACKGROUND_TOP,
                   bottom: tuple[float, float, float] = BACKGROUND_BOTTOM) -> None:
    """Background gradient colours (RGB in [0, 1])."""
    vis["/Background"].set_property("top_color", list(top))
    vis["/Background"].set_property("bottom_color", list(bottom))


def hide_helpers(vis: Any) -> None:
    """Hide meshcat's floor grid and world axes (the world origin is the camera's
    target, not the robot's base; the scene draws its own base axes)."""
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
