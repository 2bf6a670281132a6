"""SimArm: a MuJoCo scene's arm behind the interface of :class:`~optgrasp.hardware.arm.ArmDriver`.

:func:`optgrasp.pipeline.pick` drives it exactly as it drives the servo chain:
``read_state``, ``execute_samples``, ``open_gripper``, ``close_gripper``,
``stop`` and ``wait``. Set points go to the scene's position actuators and are
held between samples, as a servo bus holds the last goal; the physics is stepped
in *simulated* time (never wall-clock time), so a trajectory takes the same
simulated time however fast the machine is. Radians, seconds (simulated), metres.
"""

from __future__ import annotations

import math
import numbers
import time

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from optgrasp.errors import InvalidInput
from optgrasp.hardware.arm import STOP_ACTIONS
from optgrasp.hardware.samples import (
    ArmState,
    ExecutionReport,
    check_q,
    check_rate,
    check_samples,
    check_speed,
)
from optgrasp.sim.scene import SimScene, finger_angle

#: widest gap (m) between the fingertips' inner faces the scene's fingers are commanded to
MAX_WIDTH = 0.10
#: how far (rad) a sample may lie outside a joint limit and be taken as the limit itself:
#: floating-point rounding only (a segment that ends exactly at a limit can sample its end
#: a few 1e-16 rad beyond it). Anything further is refused, as ArmDriver refuses it.
LIMIT_SLACK = 1e-9


def _width(name: str, value: float) -> float:
    number = isinstance(value, numbers.Real) and not isinstance(value, bool)
    if not number or not math.isfinite(value) or not 0.0 <= value <= MAX_WIDTH:
        raise InvalidInput(f"{name} must be a gripper width in [0, {MAX_WIDTH}] m, got {value!r}")
    return float(value)


class SimArm:
    """Drive the arm and fingers of ``sim`` like an :class:`~optgrasp.hardware.arm.ArmDriver`.

    Joint limits are the MuJoCo model's (equal to the URDF's); ``velocity_limit``
    (rad/s, optional) bounds streamed samples as the real driver does. The gripper
    opens to ``open_width`` and closes toward ``close_width`` (m between the
    fingertips' inner faces); the grip force is the scene's finger torque limit
    (:class:`~optgrasp.sim.scene.ServoGains`), so the gripper calls take no torque
    limit. Creating the driver is its ``connect()``: actuation on, the arm's set
    points at its measured position.

    Timing is simulated: :meth:`execute_samples` reports ``duration_s`` in simulated
    seconds, ``achieved_rate_hz`` equal to the commanded rate and no deadline misses
    (nothing can be late in simulated time); ``max_lateness_s`` is only the rounding
    of the sample times to the physics timestep, and ``cycle_median_s`` /
    ``cycle_p95_s`` are the simulated time each set point was held. ``ArmState.time_s``
    is the simulated time (``data.time``), not ``time.monotonic()``.
    """

    def __init__(self, sim: SimScene, *, velocity_limit: ArrayLike | None = None,
                 open_width: float = MAX_WIDTH, close_width: float = 0.0,
                 on_error: str = "hold") -> None:
        if not isinstance(sim, SimScene):
            raise InvalidInput(f"sim must be a SimScene, got {type(sim).__name__}")
        m = sim.model
        self.sim = sim
        self.joint_names: tuple[str, ...] = tuple(sim.arm_joints)
        jid = m.actuator_trnid[sim.arm_act, 0]
        self.lower = m.jnt_range[jid, 0].astype(float)
        self.upper = m.jnt_range[jid, 1].astype(float)
        self.velocity_limit = None
        if velocity_limit is not None:
            vl = np.asarray(velocity_limit, dtype=float)
            if vl.shape != self.lower.shape or not np.all(vl > 0):
                raise InvalidInput(f"velocity_limit must be {len(self.lower)} positive values "
                                   f"(rad/s), got {vl!r}")
            self.velocity_limit = vl
        if on_error not in STOP_ACTIONS:
            raise InvalidInput(f"on_error must be one of {STOP_ACTIONS}, got {on_error!r}")
        self.on_error = on_error
        self.open_width = _width("open_width", open_width)
        self.close_width = _width("close_width", close_width)
        if self.close_width > self.open_width:
            raise InvalidInput(f"close_width {self.close_width} m is wider than open_width "
                               f"{self.open_width} m")
        fid = m.actuator_trnid[sim.finger_act, 0]
        self._finger_lo, self._finger_hi = m.jnt_range[fid, 0], m.jnt_range[fid, 1]
        self._effort = m.actuator_forcerange[sim.arm_act, 1].astype(float)
        # MuJoCo's position actuator damps the joint's absolute velocity (force = kp (ctrl - q)
        # - kv qd), a servo's derivative term damps the error's rate: the set point led by
        # (kv / kp) times the sample's velocity gives the servo's kp e + kv de/dt, without
        # the lag of kv / kp seconds that MuJoCo's damping alone adds to every move
        self._lead = -m.actuator_biasprm[sim.arm_act, 2] / m.actuator_gainprm[sim.arm_act, 0]
        self.timestep = float(m.opt.timestep)
        #: largest |measured - commanded| (rad) over every sample streamed so far
        self.track_error = 0.0
        #: why the last :meth:`execute_samples` refused to start (the arm too far from the
        #: trajectory's first sample, e.g. blocked by a collision), else None
        self.refused: str | None = None
        #: wall-clock time (s) spent stepping the physics
        self.physics_wall_s = 0.0
        self._torque(True)
        sim.data.ctrl[sim.arm_act] = np.clip(sim.arm_q(), self.lower, self.upper)
        self.last_state: ArmState | None = None

    # --- physics ----------------------------------------------------------------------
    def _torque(self, on: bool) -> None:
        """Actuation on or off for every actuator of the model (arm and fingers)."""
        flag = int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)
        if on:
            self.sim.model.opt.disableflags &= ~flag
        else:
            self.sim.model.opt.disableflags |= flag

    @property
    def torque_enabled(self) -> bool:
        """Whether the actuators produce force (False after ``stop(torque_off=True)``)."""
        return not self.sim.model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)

    def _steps(self, seconds: float) -> int:
        """Number of physics steps closest to ``seconds`` (s, simulated)."""
        return int(round(seconds / self.timestep))

    def _advance(self, steps: int) -> None:
        w0 = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(self.sim.model, self.sim.data)
        self.physics_wall_s += time.perf_counter() - w0

    def wait(self, seconds: float) -> None:
        """Hold every set point and step the physics for ``seconds`` (s, simulated;
        rounded up to whole timesteps)."""
        number = isinstance(seconds, numbers.Real) and not isinstance(seconds, bool)
        if not number or not math.isfinite(seconds) or seconds < 0:
            raise InvalidInput(f"wait needs a finite duration >= 0 (s), got {seconds!r}")
        self._advance(int(math.ceil(seconds / self.timestep - 1e-9)))

    # --- state --------------------------------------------------------------------------
    def read_state(self) -> ArmState:
        """Measured joint positions (rad), speeds (rad/s) and loads (actuator force as a
        signed fraction of its limit) in the robot's joint order, at the simulated time."""
        d, s = self.sim.data, self.sim
        state = ArmState(time_s=float(d.time), q=s.arm_q(), qd=d.qvel[s.arm_dof].copy(),
                         load=d.actuator_force[s.arm_act] / self._effort, slave_load={})
        self.last_state = state
        return state

    def send(self, q: ArrayLike) -> None:
        """Set the arm's set points to ``q`` (rad, joint order); refused outside the limits."""
        self.sim.data.ctrl[self.sim.arm_act] = check_q(self._snap(q), self.lower, self.upper,
                                                       self.joint_names)

    def _snap(self, q: ArrayLike) -> ArrayLike:
        """``q`` (rad, (N, nq) or (nq,)) with values within :data:`LIMIT_SLACK` outside a
        limit moved onto it; anything else (wrong shape, NaN, far outside) unchanged, for
        the checks to refuse."""
        arr = np.asarray(q, dtype=float)
        if arr.ndim not in (1, 2) or arr.shape[-1] != self.lower.size:
            return q
        low = (arr < self.lower) & (arr >= self.lower - LIMIT_SLACK)
        high = (arr > self.upper) & (arr <= self.upper + LIMIT_SLACK)
        return np.where(low, self.lower, np.where(high, self.upper, arr))

    # --- streaming ------------------------------------------------------------------------
    def execute_samples(self, t: ArrayLike, q: ArrayLike, qd: ArrayLike | None = None, *,
                        on_error: str | None = None, rate_hz: float | None = None,
                        start_tolerance: float = 0.1) -> ExecutionReport:
        """Stream joint samples ``q[k]`` (rad) at times ``t[k]`` (s, strictly increasing)
        to the position actuators, validated as :meth:`ArmDriver.execute_samples
        <optgrasp.hardware.arm.ArmDriver.execute_samples>` does (shapes, NaN, time steps,
        limits, speeds, a first sample within ``start_tolerance`` rad of the measured
        position; a sample within :data:`LIMIT_SLACK` of a limit is taken as the limit).
        Sample k is the set point from ``t[k]`` until ``t[k + 1]`` (simulated,
        on the timestep grid); the following error is the MuJoCo joint position minus
        the set point when it is sent, as the real driver measures it. The call returns
        right after the last sample is sent, as on the bus. There is no bus to fail, so
        the status is always "completed"; ``on_error`` is only checked. A refused start
        (InvalidInput, nothing sent) is also kept in :attr:`refused`."""
        action = self.on_error if on_error is None else on_error
        if action not in STOP_ACTIONS:
            raise InvalidInput(f"on_error must be one of {STOP_ACTIONS}, got {action!r}")
        t, q, qd = check_samples(t, self._snap(q), qd, self.lower, self.upper, self.joint_names)
        if self.velocity_limit is not None:
            check_speed(t, q, qd, self.velocity_limit, self.joint_names)
        n, nq = q.shape
        if rate_hz is None:
            rate_hz = 1.0 / float(np.median(np.diff(t))) if n > 1 else 0.0
        else:
            rate_hz = check_rate(rate_hz)
        self.refused = None
        gap = np.abs(self.sim.arm_q() - q[0])
        if np.any(gap > start_tolerance):
            i = int(np.argmax(gap))
            self.refused = (f"trajectory starts {gap[i]:.4f} rad away from the measured position "
                            f"of joint {self.joint_names[i]} (tolerance {start_tolerance} rad)")
            raise InvalidInput(self.refused)
        at = np.array([self._steps(v) for v in t - t[0]])  # physics step of each sample
        held = np.diff(at) * self.timestep
        lateness = np.maximum(at * self.timestep - (t - t[0]), 0.0)
        ferr = np.zeros((n, nq))
        d, act = self.sim.data, self.sim.arm_act
        lead = np.zeros_like(q) if qd is None else qd * self._lead
        for k in range(n):
            d.ctrl[act] = q[k] + lead[k]
            ferr[k] = self.sim.arm_q() - q[k]
            if k + 1 < n:
                self._advance(int(at[k + 1] - at[k]))
        self.read_state()
        peak = np.abs(ferr).max(axis=0)
        self.track_error = max(self.track_error, float(peak.max()))
        return ExecutionReport(
            status="completed", error=None, stop_action=None, rate_hz=float(rate_hz),
            n_samples=n, n_sent=n, duration_s=float(at[-1] * self.timestep),
            achieved_rate_hz=float(rate_hz) if n > 1 else 0.0, deadline_misses=0,
            max_lateness_s=float(lateness.max()),
            cycle_median_s=float(np.median(held)) if n > 1 else 0.0,
            cycle_p95_s=float(np.percentile(held, 95)) if n > 1 else 0.0,
            following_error_max=peak, following_error_rms=np.sqrt((ferr**2).mean(axis=0)),
        )

    def stop(self, *, torque_off: bool = True) -> None:
        """Stop: every actuator's force to zero (arm and fingers; the arm falls under
        gravity; the model keeps actuation off until a new ``SimArm`` is made), or with
        ``torque_off=False`` hold the arm at its measured position (clipped into the
        limits)."""
        if torque_off:
            self._torque(False)
        else:
            self.sim.data.ctrl[self.sim.arm_act] = np.clip(self.sim.arm_q(), self.lower,
                                                           self.upper)

    # --- gripper ------------------------------------------------------------------------
    def _fingers(self, width: float) -> None:
        a = finger_angle(width)
        self.sim.data.ctrl[self.sim.finger_act] = np.clip(a, self._finger_lo, self._finger_hi)

    def open_gripper(self) -> None:
        """Set the fingers to ``open_width``; they move as the physics is stepped."""
        self._fingers(self.open_width)

    def close_gripper(self) -> None:
        """Set the fingers toward ``close_width``; an object between them stops them and
        is squeezed with the finger actuators' force limit."""
        self._fingers(self.close_width)
