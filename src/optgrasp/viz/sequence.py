"""A whole clearing of the table as one meshcat scene: every pick and place in one animation.

Base frame, metres, seconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from optgrasp.errors import InvalidInput
from optgrasp.viz import shapes
from optgrasp.viz.scene import SceneView, build_view

BIN_RGB = (0.35, 0.45, 0.75)


@dataclass(frozen=True, eq=False)
class ChainedMotion:
    """Trajectories played one after the other (each from rest to rest), with the
    ``duration`` and ``sample(dt)`` of a single trajectory."""

    parts: tuple[Any, ...]

    def __post_init__(self) -> None:
        if not self.parts:
            raise InvalidInput("ChainedMotion needs at least one trajectory")

    @property
    def duration(self) -> float:
        return float(sum(p.duration for p in self.parts))

    def sample(self, dt: float) -> tuple[NDArray[np.float64], ...]:
        """Times (from 0), positions and velocities every ``dt`` s within each part, the
        parts' samples one after the other."""
        ts, qs, qds, t0 = [], [], [], 0.0
        for k, p in enumerate(self.parts):
            t, q, qd = p.sample(dt)
            start = 0 if k == 0 else 1  # a part starts where the last one stopped
            ts.append(t[start:] + t0)
            qs.append(q[start:])
            qds.append(qd[start:])
            t0 += p.duration
        return np.concatenate(ts), np.concatenate(qs), np.concatenate(qds)


def clear_motions(report) -> tuple[Any, ...]:
    """The trajectories a :class:`~optgrasp.clear.ClearReport` executed, in order: each
    object's pick (when it ran on the arm) and carry to the place."""
    out = []
    for o in report.objects:
        pick = o.pick
        if pick is not None and pick.executions and pick.trajectory is not None:
            out.append(pick.trajectory)
        if o.placed and o.carry is not None:
            out.append(o.carry)
    return tuple(out)


def clear_view(robot, report, region=None, fps: float = 30.0) -> SceneView:
    """The scene of the first perception (cloud, table, objects), the robot moving through
    every pick and place of ``report`` and the place ``region`` (a translucent box)."""
    first = next((o.pick for o in report.objects if o.pick is not None), None)
    motions = clear_motions(report)
    scene = first.scene if first is not None else report.scene
    cloud = first.cloud if first is not None else None
    view = build_view(robot, scene=scene, cloud=cloud,
                      trajectory=ChainedMotion(motions) if motions else None, fps=fps)
    if region is not None:
        height = max(region.wall_height, 0.005)
        T = region.frame
        T[:3, 3] += (0.0, 0.0, height / 2)
        node = view.root["bin"]
        node.set_object(shapes.box((*region.size, height), BIN_RGB, opacity=0.35))
        node.set_transform(T)
    return view
