"""A synthetic table for :func:`optgrasp.clear.clear_table`: rendered anew on every look,
without the objects the robot has taken.

The world, not the planner, decides what a grasp took: the object whose box holds the
grasp point (the tool's origin, within ``reach`` m). Base frame, metres.
"""

from __future__ import annotations

import numpy as np

from optgrasp.collision.geometry import BoxObstacle, box_point_distance
from optgrasp.errors import InvalidInput
from optgrasp.perception.synthetic import SceneObject, make_scene


class SyntheticTable:
    """``objects`` (:class:`~optgrasp.perception.synthetic.SceneObject`) on a synthetic
    table seen from ``camera_pose`` (4x4, base frame); calling it renders the cloud (base
    frame) of the objects still there, with noise seeded by ``seed`` and the look's number.
    ``make_scene_options`` go to :func:`~optgrasp.perception.synthetic.make_scene`."""

    def __init__(self, objects, camera_pose, *, seed: int = 0, reach: float = 0.02,
                 **make_scene_options) -> None:
        objects = tuple(objects)
        for o in objects:
            if not isinstance(o, SceneObject):
                raise InvalidInput(f"objects must be SceneObject instances, got "
                                   f"{type(o).__name__}")
        self.objects = list(objects)
        self.taken: list[SceneObject] = []
        self.camera_pose = np.asarray(camera_pose, float)
        self.seed, self.reach, self.options = seed, float(reach), make_scene_options
        self.looks = 0
        self.last = None

    def __call__(self):
        """The cloud (base frame) of the table as it is now."""
        self.last = make_scene(self.objects, camera_pose=self.camera_pose,
                               rng=self.seed + self.looks, **self.options)
        self.looks += 1
        return self.last.cloud

    def take(self, grasp_pose) -> SceneObject | None:
        """Remove the object whose box holds the grasp point of ``grasp_pose`` (4x4, base
        frame), within ``reach``; None when no box does (nothing was taken)."""
        if self.last is None or not self.objects:
            return None
        p = np.asarray(grasp_pose, float)[:3, 3]
        poses = [o.pose(self.last.table.height) for o in self.objects]
        d = [float(box_point_distance(BoxObstacle(T, np.asarray(o.size)), p[None])[0])
             for o, T in zip(self.objects, poses, strict=True)]
        k = int(np.argmin(d))
        if d[k] > self.reach:
            return None
        self.taken.append(self.objects.pop(k))
        return self.taken[-1]

    def put_back(self) -> SceneObject | None:
        """Return the object taken last to where it stood (the robot set it down again where
        it picked it); None when nothing was taken."""
        if not self.taken:
            return None
        self.objects.append(self.taken.pop())
        return self.objects[-1]
