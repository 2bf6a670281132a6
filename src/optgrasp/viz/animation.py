"""A trajectory as a meshcat animation of the robot's moving bodies.

The trajectory is anything with ``.duration`` (s) and ``.sample(dt) -> (t, q, qd)``
(:class:`optgrasp.motion.Trajectory`); it is sampled at ``fps`` frames per
second and every body that moves with the arm gets one keyframe per sample.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import meshcat.animation as ma
import numpy as np
from numpy.typing import NDArray

from optgrasp.errors import InvalidInput
from optgrasp.viz import checks
from optgrasp.viz.robot import RobotView

DEFAULT_FPS = 30.0
#: Most frames of one animation (10 min at 30 fps); longer trajectories need a lower fps.
MAX_FRAMES = 18_000


@dataclass(frozen=True, eq=False)
class Samples:
    """A sampled trajectory: times ``t`` (N,) s and configurations ``q`` (N, nq) rad."""

    t: NDArray[np.float64]
    q: NDArray[np.float64]


def sample_trajectory(trajectory: Any, nq: int, joint_names: tuple[str, ...] | list[str],
                      fps: float = DEFAULT_FPS) -> Samples:
    """Sample ``trajectory`` every ``1 / fps`` s and check the result."""
    fps = checks.positive(fps, "fps")
    if not (hasattr(trajectory, "sample") and hasattr(trajectory, "duration")):
        raise InvalidInput("trajectory must have .duration and .sample(dt) (a Trajectory), "
                           f"got {type(trajectory).__name__}")
    duration = trajectory.duration
    try:
        duration = float(duration)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"trajectory.duration is not a number: {duration!r}") from exc
    if not (np.isfinite(duration) and duration >= 0):
        raise InvalidInput(f"trajectory.duration must be finite and >= 0 s, got {duration!r}")
    if duration * fps > MAX_FRAMES:
        raise InvalidInput(f"trajectory of {duration:.1f} s at {fps} fps exceeds {MAX_FRAMES} "
                           "frames; lower fps")
    out = trajectory.sample(1.0 / fps)
    try:
        t, q = np.asarray(out[0], dtype=float), np.asarray(out[1], dtype=float)
    except (TypeError, ValueError, IndexError) as exc:
        raise InvalidInput(f"trajectory.sample must return (t, q, qd) arrays, got {out!r}") from exc
    if t.ndim != 1 or t.size == 0:
        raise InvalidInput("trajectory.sample times must be a non-empty 1-D array, got shape "
                           f"{t.shape}")
    if q.shape != (t.size, nq):
        raise InvalidInput(f"trajectory.sample q must have shape ({t.size}, {nq}), got {q.shape}")
    bad_t = np.flatnonzero(~np.isfinite(t))
    if bad_t.size:
        raise InvalidInput(f"trajectory time at sample {bad_t[0]} is {float(t[bad_t[0]])}")
    bad = np.argwhere(~np.isfinite(q))
    if bad.size:
        k, j = bad[0]
        raise InvalidInput(f"trajectory q at sample {k} (t = {t[k]:.3f} s) is {float(q[k, j])} "
                           f"for joint {joint_names[j]!r}: {q[k].tolist()}")
    if np.any(np.diff(t) < 0):
        k = int(np.flatnonzero(np.diff(t) < 0)[0])
        raise InvalidInput(f"trajectory times decrease at sample {k + 1}: {t[k]} then {t[k + 1]}")
    return Samples(t=t, q=q)


def robot_animation(view: RobotView, vis: Any, samples: Samples,
                    fps: float = DEFAULT_FPS) -> ma.Animation:
    """An animation of the bodies (under ``vis``, as drawn by ``view.draw``) through ``samples``."""
    anim = ma.Animation(default_framerate=fps)
    moving = {view.model.names[j] for j in view.moving_ids}
    t0 = samples.t[0]
    for t, q in zip(samples.t, samples.q, strict=True):
        with anim.at_frame(vis, (t - t0) * fps) as frame:
            for name, T in view.poses(q).items():
                if name in moving:
                    frame[name].set_transform(T)
    return anim
