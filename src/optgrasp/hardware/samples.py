"""Joint-space samples for streaming: validation, and the result of a streamed run."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgrasp.errors import InvalidInput


class SampledTrajectory(Protocol):
    """Anything that samples itself at a fixed step ``dt`` (s):
    ``t`` shape (N,), ``q`` and ``qd`` shape (N, nq), radians and rad/s."""

    def sample(self, dt: float) -> tuple[ArrayLike, ArrayLike, ArrayLike]: ...


#: largest gap (rad) between a joint's measured position and the first sample streamed to
#: it: further away, the arm is not where the trajectory starts (it was stopped, or the
#: plan is stale) and streaming is refused; about 6 deg, above the servos' settling error
START_TOLERANCE = 0.1

#: highest streaming rate (Hz): a Protocol 1.0 control cycle of 8 servos takes about
#: 0.3 ms at best, so faster rates only queue goals
MAX_RATE_HZ = 1000.0


def check_rate(rate_hz: float) -> float:
    """The streaming rate as a float; InvalidInput unless finite, positive and at most
    :data:`MAX_RATE_HZ`."""
    number = isinstance(rate_hz, numbers.Real) and not isinstance(rate_hz, bool)
    if not number or not math.isfinite(rate_hz) or rate_hz <= 0:
        raise InvalidInput(f"rate_hz must be a finite positive number, got {rate_hz!r}")
    if rate_hz > MAX_RATE_HZ:
        raise InvalidInput(f"rate_hz must be in (0, {MAX_RATE_HZ:g}] Hz, got {rate_hz!r}")
    return float(rate_hz)


def check_duration(seconds: float, what: str = "wait") -> float:
    """``seconds`` (s) as a float; InvalidInput unless it is a finite real number >= 0."""
    number = isinstance(seconds, numbers.Real) and not isinstance(seconds, bool)
    if not number or not math.isfinite(seconds) or seconds < 0:
        raise InvalidInput(f"{what} needs a finite duration >= 0 (s), got {seconds!r}")
    return float(seconds)


def _real(values: ArrayLike, what: str) -> NDArray[np.float64]:
    """``values`` as a float array; InvalidInput for complex, boolean or non-numeric input
    (a complex value would otherwise lose its imaginary part without a word)."""
    arr = np.asarray(values)
    if arr.dtype.kind not in "iuf":
        raise InvalidInput(f"{what} must be real numbers (rad), got dtype {arr.dtype}")
    return arr.astype(float)


def check_q(q: ArrayLike, lower: NDArray[np.float64], upper: NDArray[np.float64],
            names: tuple[str, ...], what: str = "q") -> NDArray[np.float64]:
    """One joint vector (rad), shape (nq,), finite and inside [lower, upper]; never clamped."""
    arr = _real(q, what)
    if arr.shape != lower.shape:
        raise InvalidInput(f"{what} must have shape {lower.shape}, got {arr.shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        joints = [names[i] for i in np.flatnonzero(bad)]
        raise InvalidInput(f"{what} has non-finite values at joint(s) {joints}")
    out = (arr < lower) | (arr > upper)
    if out.any():
        i = int(np.flatnonzero(out)[0])
        raise InvalidInput(
            f"{what}: joint {names[i]} = {arr[i]:.6g} rad is outside its limits "
            f"[{lower[i]:.6g}, {upper[i]:.6g}]"
        )
    return arr


def check_samples(t: ArrayLike, q: ArrayLike, qd: ArrayLike | None, lower: NDArray[np.float64],
                  upper: NDArray[np.float64], names: tuple[str, ...]
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64] | None]:
    """Validate a whole sampled trajectory before anything is sent."""
    t = _real(t, "t")
    q = _real(q, "q")
    nq = lower.shape[0]
    if t.ndim != 1 or t.shape[0] < 1:
        raise InvalidInput(f"t must have shape (N,) with N >= 1, got {t.shape}")
    if q.shape != (t.shape[0], nq):
        raise InvalidInput(f"q must have shape ({t.shape[0]}, {nq}), got {q.shape}")
    if not np.all(np.isfinite(t)):
        where = np.flatnonzero(~np.isfinite(t))[:5].tolist()
        raise InvalidInput(f"t has non-finite values at sample(s) {where}")
    steps = np.diff(t)
    if np.any(steps <= 0):
        i = int(np.flatnonzero(steps <= 0)[0])
        raise InvalidInput(f"time step t[{i + 1}] - t[{i}] = {steps[i]:.6g} s must be > 0")
    rows = ~np.all(np.isfinite(q), axis=1)
    if rows.any():
        where = np.flatnonzero(rows)[:5].tolist()
        raise InvalidInput(f"q has non-finite values (NaN/inf) at sample(s) {where}")
    out = (q < lower) | (q > upper)
    if out.any():
        k, j = (int(v) for v in np.argwhere(out)[0])
        raise InvalidInput(
            f"sample {k}: joint {names[j]} = {q[k, j]:.6g} rad is outside its limits "
            f"[{lower[j]:.6g}, {upper[j]:.6g}]"
        )
    if qd is not None:
        qd = _real(qd, "qd")
        if qd.shape != q.shape:
            raise InvalidInput(f"qd must have shape {q.shape}, got {qd.shape}")
        if not np.all(np.isfinite(qd)):
            raise InvalidInput("qd has non-finite values (NaN/inf)")
    return t, q, qd


def check_speed(t: NDArray[np.float64], q: NDArray[np.float64], qd: NDArray[np.float64] | None,
                limit: NDArray[np.float64], names: tuple[str, ...]) -> None:
    """Refuse samples whose speed (|qd|, and |dq/dt| between samples) exceeds ``limit`` (rad/s)."""
    speeds = []
    if len(t) > 1:
        speeds.append(("between samples", np.abs(np.diff(q, axis=0)) / np.diff(t)[:, None]))
    if qd is not None:
        speeds.append(("in qd", np.abs(qd)))
    for what, v in speeds:
        over = v > limit * (1.0 + 1e-6)
        if over.any():
            k, j = (int(x) for x in np.argwhere(over)[0])
            raise InvalidInput(
                f"sample {k}: joint {names[j]} moves at {v[k, j]:.6g} rad/s ({what}), above its "
                f"velocity limit {limit[j]:.6g} rad/s"
            )


@dataclass(frozen=True)
class ArmState:
    """Measured joint state at ``time_s`` (``time.monotonic()``, s): ``q`` (rad), ``qd``
    (rad/s), ``load`` (signed fraction of the maximum torque), per joint in the driver's
    joint order; ``slave_load`` per slave ID."""

    time_s: float
    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    load: NDArray[np.float64]
    slave_load: dict[int, float]


class ServoHealth(StrEnum):
    """What one servo did, as last read back."""

    OK = "ok"                  # answered without error bits
    NO_REPLY = "no_reply"      # did not answer in time
    ERROR = "error"            # answered with error bits (overload, overheating, ...)
    BEHIND = "behind"          # answered, but lagged its goal beyond the bound
                               # (stall, ignored goals)
    UNKNOWN = "unknown"        # not read back


@dataclass(frozen=True)
class ServoStatus:
    """One servo after a streamed run or a stop: ``role`` (joint name, "<joint> slave" or
    "gripper"), ``health``, the error bits it reported, and a one-line ``detail``."""

    id: int
    role: str
    health: ServoHealth
    error_flags: int = 0
    detail: str = ""


class StopAction(StrEnum):
    """How the arm was stopped: holding the measured position, with torque off, or not at
    all because no servo confirmed either (``FAILED``); ``NONE`` when nothing was stopped."""

    HOLD = "hold"
    TORQUE_OFF = "torque_off"
    FAILED = "failed"
    NONE = "none"


class ExecutionStatus(StrEnum):
    """How a streamed run ended."""

    COMPLETED = "completed"
    BUS_ERROR = "bus_error"            # a packet was lost or garbled
    SERVO_ERROR = "servo_error"        # a servo reported error bits
    TRACKING_ERROR = "tracking_error"  # a joint lagged its goal beyond the bound


@dataclass(frozen=True)
class StopReport:
    """A stop: its :class:`StopAction` (``FAILED`` when no servo confirmed it), the IDs
    that read back the stop (``confirmed``) and those that did not."""

    action: StopAction
    confirmed: tuple[int, ...]
    unconfirmed: tuple[int, ...]
    servos: tuple[ServoStatus, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "action", StopAction(self.action))


@dataclass(frozen=True)
class GripperState:
    """Finger servos as read back, keyed by servo ID: angle (rad, the map's finger frame),
    goal position (ticks), torque on; and the health of each. ``width`` is the gap (m)
    between the fingertips' inner faces when the driver measures it (the MuJoCo arm, from its
    finger joints), None when it does not: the servo chain knows its fingers' angles, and
    turns them into a width only through the servo map's ASSUMED open and closed angles."""

    angle: dict[int, float]
    goal_ticks: dict[int, int]
    torque_on: dict[int, bool]
    servos: tuple[ServoStatus, ...]
    width: float | None = None

    @property
    def ok(self) -> bool:
        return all(s.health is ServoHealth.OK for s in self.servos)


@dataclass(frozen=True)
class ExecutionReport:
    """Outcome of :meth:`ArmDriver.execute`.

    ``status`` is ``"completed"``, ``"bus_error"``, ``"servo_error"`` or
    ``"tracking_error"`` (a joint lagged its goal beyond the driver's
    ``max_following_error``: a stalled servo, or one that ignores its goals); after
    an error the arm was stopped with ``stop_action`` (``"hold"`` or
    ``"torque_off"``, confirmed by reading the servos back; ``"failed"`` when no
    servo confirmed either). ``servos`` is each servo's status as last read back
    and ``stop_unconfirmed`` the IDs that did not confirm the stop.
    Following error = measured - commanded position (rad), per joint.
    """

    status: ExecutionStatus
    error: str | None
    stop_action: StopAction | None
    rate_hz: float
    n_samples: int
    n_sent: int
    duration_s: float
    achieved_rate_hz: float
    deadline_misses: int
    max_lateness_s: float
    cycle_median_s: float
    cycle_p95_s: float
    following_error_max: NDArray[np.float64]
    following_error_rms: NDArray[np.float64]
    servos: tuple[ServoStatus, ...] = ()
    stop_unconfirmed: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", ExecutionStatus(self.status))
        if self.stop_action is not None:
            object.__setattr__(self, "stop_action", StopAction(self.stop_action))

    @property
    def ok(self) -> bool:
        return self.status is ExecutionStatus.COMPLETED
