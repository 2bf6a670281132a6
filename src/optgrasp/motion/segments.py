"""Result types of the motion stage: segments of a pick and the trajectory they form.

A :class:`Trajectory` is a chain of state-to-state segments; each moving
segment holds one offline ruckig trajectory (rest to rest), a hold segment
keeps the arm still (while the gripper closes). Times in seconds from the
start of the trajectory, joint values in rad, rad/s and rad/s^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgrasp.errors import InvalidInput
from optgrasp.motion.settings import MotionSettings


class SegmentStatus(StrEnum):
    """A segment's status, and a trajectory's (its first failing segment's)."""

    OK = "ok"
    JOINT_LIMITS = "joint_limits"
    TABLE_COLLISION = "table_collision"
    OBJECT_COLLISION = "object_collision"
    OBSTACLE_COLLISION = "obstacle_collision"
    SELF_COLLISION = "self_collision"
    RUCKIG_ERROR = "ruckig_error"


OK = SegmentStatus.OK
STATUSES = tuple(SegmentStatus)
#: Rounding (rad) of ruckig's sampled positions past a segment's end values.
ROUNDING = 1e-12
#: Largest number of samples ``sample`` returns.
MAX_SAMPLES = 10_000_000


@dataclass(frozen=True)
class GripperCommand:
    """Gripper target of a segment: ``action`` "open" or "close" to ``width`` (m,
    between the fingertips), issued at the segment's start."""

    action: str
    width: float


@dataclass(frozen=True)
class Clearance:
    """Smallest sampled clearance (m, negative = penetration) of a segment to the table,
    to the object and to the other obstacles (``obstacle_name`` says which; a conservative
    value, see :mod:`optgrasp.collision.obstacles`, and above 3 cm only a lower bound: the
    check refines no farther), the shape and the time (s, from the
    segment's start) where it occurs; ``None`` where that obstacle was not checked.
    ``resolution`` (m) bounds how far below the sampled values the clearance can dip
    between two samples (half the largest motion of any point of the arm between them,
    joints moving monotonically).
    ``self_distance`` is the smallest sampled distance between two of the robot's own links
    (``self_pair``), exact below the self-collision margin and a lower bound above it;
    ``None`` when the robot has no self-collision check."""

    resolution: float = 0.0
    table: float | None = None
    table_shape: str = ""
    table_time: float | None = None
    target: float | None = None
    target_shape: str = ""
    target_time: float | None = None
    obstacle: float | None = None
    obstacle_shape: str = ""
    obstacle_name: str = ""
    obstacle_time: float | None = None
    self_distance: float | None = None
    self_pair: str = ""
    self_time: float | None = None


@dataclass(frozen=True, eq=False)
class Segment:
    """One state-to-state piece: from ``q_from`` to ``q_to`` in ``duration`` s from
    ``t_start``, with the per-joint limits it was planned with (zero for a hold)."""

    name: str
    t_start: float
    duration: float
    q_from: NDArray[np.float64]
    q_to: NDArray[np.float64]
    velocity_limit: NDArray[np.float64]
    acceleration_limit: NDArray[np.float64]
    jerk_limit: NDArray[np.float64]
    near: bool
    gripper: GripperCommand | None
    clearance: Clearance
    status: SegmentStatus = OK
    message: str = ""
    ruckig: Any = field(default=None, repr=False)  # ruckig.Trajectory; None for a hold

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", SegmentStatus(self.status))

    @property
    def t_end(self) -> float:
        return self.t_start + self.duration

    @property
    def is_hold(self) -> bool:
        return self.ruckig is None

    def states(self, t_local: ArrayLike) -> tuple[NDArray[np.float64], ...]:
        """Positions, velocities, accelerations (len(t), nq) at times from the segment's start."""
        t = np.clip(np.asarray(t_local, dtype=float).reshape(-1), 0.0, self.duration)
        nq = self.q_from.size
        if self.ruckig is None:
            q = np.broadcast_to(self.q_from, (t.size, nq)).copy()
            return q, np.zeros((t.size, nq)), np.zeros((t.size, nq))
        out = np.empty((3, t.size, nq))
        at = self.ruckig.at_time
        for i, ti in enumerate(t.tolist()):
            out[:, i] = at(ti)
        # ruckig's positions can pass the end values by rounding (1e-16 rad), and a driver
        # refuses a sample beyond a joint limit by any amount: snap those onto the ends
        q, lo, hi = out[0], np.minimum(self.q_from, self.q_to), np.maximum(self.q_from, self.q_to)
        q[:] = np.where((q > hi) & (q <= hi + ROUNDING), hi, q)
        q[:] = np.where((q < lo) & (q >= lo - ROUNDING), lo, q)
        return out[0], out[1], out[2]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A pick (or any chain of configurations) as timed segments.

    ``status`` is "ok" or the status of the first failing segment, ``message``
    says why; ``plan_time_s`` is the time spent in ruckig and in the joint-limit
    checks of its extrema, ``check_time_s`` the time of the sampled collision
    checks; ``settings`` produced it.
    """

    segments: tuple[Segment, ...]
    joint_names: tuple[str, ...]
    status: SegmentStatus
    message: str
    settings: MotionSettings
    plan_time_s: float
    check_time_s: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", SegmentStatus(self.status))

    @property
    def success(self) -> bool:
        return self.status is OK

    @property
    def duration(self) -> float:
        """Total duration (s)."""
        return self.segments[-1].t_end if self.segments else 0.0

    @property
    def nq(self) -> int:
        return len(self.joint_names)

    def segment(self, name: str) -> Segment:
        """The segment called ``name``."""
        for s in self.segments:
            if s.name == name:
                return s
        raise InvalidInput(f"no segment {name!r}; segments: {[s.name for s in self.segments]}")

    def gripper_events(self) -> tuple[tuple[float, GripperCommand], ...]:
        """(time s, command) of every gripper command, in order."""
        return tuple((s.t_start, s.gripper) for s in self.segments if s.gripper is not None)

    def states_at(self, times: ArrayLike) -> tuple[NDArray[np.float64], ...]:
        """Positions, velocities, accelerations (N, nq) at ``times`` (N,) s, each within
        [0, duration]."""
        t = np.asarray(times, dtype=float).reshape(-1)
        if not np.all(np.isfinite(t)):
            raise InvalidInput(f"times must be finite, got {t[~np.isfinite(t)][:5].tolist()}")
        if t.size and (t.min() < 0.0 or t.max() > self.duration + 1e-12):
            raise InvalidInput(f"times must lie in [0, {self.duration}] s, got "
                               f"[{t.min()}, {t.max()}]")
        if not self.segments:
            raise InvalidInput("the trajectory has no segments to sample")
        out = np.empty((3, t.size, self.nq))
        starts = np.array([s.t_start for s in self.segments])
        idx = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.segments) - 1)
        for k in np.unique(idx):
            sel = idx == k
            seg = self.segments[k]
            out[:, sel] = seg.states(t[sel] - seg.t_start)
        return out[0], out[1], out[2]

    def sample_states(self, dt: float) -> tuple[NDArray[np.float64], ...]:
        """Times (N,) every ``dt`` s from 0 (the end time always included, so the last
        step may be shorter) with positions, velocities, accelerations (N, nq)."""
        t = self._grid(dt)
        return (t, *self.states_at(t))

    def sample(self, dt: float) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                         NDArray[np.float64]]:
        """Times (N,), positions (N, nq) and velocities (N, nq) every ``dt`` s (see
        :meth:`sample_states`); what a driver streams to the servos."""
        t, q, qd, _ = self.sample_states(dt)
        return t, q, qd

    def _grid(self, dt: float) -> NDArray[np.float64]:
        if isinstance(dt, bool) or not isinstance(dt, (int, float, np.floating, np.integer)) \
                or not math.isfinite(dt) or dt <= 0:
            raise InvalidInput(f"dt must be a finite time step > 0 (s), got {dt!r}")
        T = self.duration
        n = int(math.floor(T / dt + 1e-9)) + 1
        if n > MAX_SAMPLES:
            raise InvalidInput(f"dt = {dt} s gives {n} samples over {T:.3f} s, more than "
                               f"{MAX_SAMPLES}")
        t = np.arange(n) * float(dt)
        if T - t[-1] > 1e-9:
            t = np.append(t, T)
        t[-1] = min(t[-1], T)
        return t
