"""SimArm: a MuJoCo scene's arm behind the interface of :class:`~optgrasp.hardware.arm.ArmDriver`.

:func:`optgrasp.pipeline.pick` drives it exactly as it drives the servo chain:
``read_state``, ``execute_samples``, ``open_gripper``, ``close_gripper``,
``read_gripper``, ``stop`` and ``wait``; the gripper calls and ``stop`` report what
they did as the real driver does (:class:`~optgrasp.hardware.samples.GripperState`,
:class:`~optgrasp.hardware.samples.StopReport`, keyed by the servo map's IDs), and
finger faults can be injected (:class:`FingerFault`). Set points go to the scene's
position actuators and are held between samples, as a servo bus holds the last goal;
the physics is stepped in *simulated* time (never wall-clock time), so a trajectory
takes the same simulated time however fast the machine is. Radians, seconds (simulated), metres.
"""

from __future__ import annotations

import math
import numbers
import time
from enum import StrEnum

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from optgrasp.errors import BusError, InvalidInput
from optgrasp.hardware.arm import STOP_ACTIONS, GripperError
from optgrasp.hardware.samples import (
    START_TOLERANCE,
    ArmState,
    ExecutionReport,
    ExecutionStatus,
    GripperState,
    ServoHealth,
    ServoStatus,
    StopAction,
    StopReport,
    check_duration,
    check_q,
    check_rate,
    check_samples,
    check_speed,
)
from optgrasp.hardware.servo_map import FingerServo, ServoMap, load_servo_map
from optgrasp.hardware.servos import rad_to_ticks
from optgrasp.sim.scene import FINGER_JOINTS, SimScene, finger_angle, finger_width

#: widest gap (m) between the fingertips' inner faces the scene's fingers are commanded to
MAX_WIDTH = 0.10
#: how far (rad) a sample may lie outside a joint limit and be taken as the limit itself:
#: floating-point rounding only (a segment that ends exactly at a limit can sample its end
#: a few 1e-16 rad beyond it). Anything further is refused, as ArmDriver refuses it.
LIMIT_SLACK = 1e-9


class FingerFault(StrEnum):
    """Faults a finger servo of :class:`SimArm` can be told to produce (until
    :meth:`SimArm.clear_faults`), as the servo chain's of the same names do."""

    DEAD = "dead"                  # no reply, and no goal is taken: the finger stays put
    IGNORE_GOALS = "ignore_goals"  # answers, but drops its goals: the finger stays put
    STALL = "stall"                # takes its goals, the shaft is blocked; no error bit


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

    ``servo_map`` (default Justina's) names the servos: its joints must be the scene's
    arm joints (a slave is its master's actuator), its two finger servos are the
    scene's finger joints in :data:`~optgrasp.sim.scene.FINGER_JOINTS` order. Finger
    angles are reported in the map's finger frame: the map's ``open_rad`` is the
    fingers' joint angle at :data:`MAX_WIDTH`, its ``closed_rad`` the angle at width 0,
    linear between (ASSUMED, as the map's gripper angles are), so a close to width 0
    writes the same goal ticks as :meth:`ArmDriver.close_gripper
    <optgrasp.hardware.arm.ArmDriver.close_gripper>`.

    Timing is simulated: :meth:`execute_samples` reports ``duration_s`` in simulated
    seconds, ``achieved_rate_hz`` equal to the commanded rate and no deadline misses
    (nothing can be late in simulated time); ``max_lateness_s`` is only the rounding
    of the sample times to the physics timestep, and ``cycle_median_s`` /
    ``cycle_p95_s`` are the simulated time each set point was held. ``ArmState.time_s``
    is the simulated time (``data.time``), not ``time.monotonic()``.
    """

    def __init__(self, sim: SimScene, *, velocity_limit: ArrayLike | None = None,
                 open_width: float = MAX_WIDTH, close_width: float = 0.0,
                 on_error: str = "hold", servo_map: ServoMap | None = None) -> None:
        if not isinstance(sim, SimScene):
            raise InvalidInput(f"sim must be a SimScene, got {type(sim).__name__}")
        m = sim.model
        self.sim = sim
        self.joint_names: tuple[str, ...] = tuple(sim.arm_joints)
        self.servo_map = load_servo_map() if servo_map is None else servo_map
        self._fingers_of_map = self._check_map(self.servo_map)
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
        self._sim_open, self._sim_closed = finger_angle(MAX_WIDTH), finger_angle(0.0)
        #: injected faults by finger servo ID
        self.faults: dict[int, FingerFault] = {}
        # the fingers' goal registers (rad, map frame): their set points when connected
        self._goal = {f.id: self._to_map(float(a)) for f, a in
                      zip(self._fingers_of_map, sim.data.ctrl[sim.finger_act], strict=True)}
        self._torque(True)
        sim.data.ctrl[sim.arm_act] = np.clip(sim.arm_q(), self.lower, self.upper)
        self.last_state: ArmState | None = None

    def _check_map(self, smap: ServoMap) -> tuple[FingerServo, ...]:
        """The map's finger servos, in the scene's finger joint order; InvalidInput unless
        the map's joints are the scene's arm joints and it has one servo per finger."""
        if not isinstance(smap, ServoMap):
            raise InvalidInput(f"servo_map must be a ServoMap, got {type(smap).__name__}")
        if set(smap.joint_names) != set(self.joint_names):
            raise InvalidInput(f"the servo map {smap.source} has joints {list(smap.joint_names)}, "
                               f"the scene's arm has {list(self.joint_names)}")
        n = len(smap.gripper.servos) if smap.gripper else 0
        if n != len(FINGER_JOINTS):
            raise InvalidInput(f"the servo map {smap.source} has {n} finger servo(s), the "
                               f"scene's gripper has {len(FINGER_JOINTS)} fingers")
        return smap.gripper.servos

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
        self._advance(int(math.ceil(check_duration(seconds) / self.timestep - 1e-9)))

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
                        start_tolerance: float = START_TOLERANCE) -> ExecutionReport:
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
            status=ExecutionStatus.COMPLETED, error=None, stop_action=None,
            rate_hz=float(rate_hz),
            n_samples=n, n_sent=n, duration_s=float(at[-1] * self.timestep),
            achieved_rate_hz=float(rate_hz) if n > 1 else 0.0, deadline_misses=0,
            max_lateness_s=float(lateness.max()),
            cycle_median_s=float(np.median(held)) if n > 1 else 0.0,
            cycle_p95_s=float(np.percentile(held, 95)) if n > 1 else 0.0,
            following_error_max=peak, following_error_rms=np.sqrt((ferr**2).mean(axis=0)),
        )

    def stop(self, *, torque_off: bool = True) -> StopReport:
        """Stop: every actuator's force to zero (arm and fingers; the arm falls under
        gravity; the model keeps actuation off until a new ``SimArm`` is made), or with
        ``torque_off=False`` hold the arm at its measured position (clipped into the
        limits). Returns the stop as :meth:`ArmDriver.stop
        <optgrasp.hardware.arm.ArmDriver.stop>` does: every servo of the map (torque off)
        or every joint servo (hold) confirms it, except a dead finger, which does not
        answer; a hold asked after a torque off reads back as the torque off it is;
        BusError when none confirmed."""
        if torque_off:
            self._torque(False)
            ids = list(self.servo_map.models())
        else:
            self.sim.data.ctrl[self.sim.arm_act] = np.clip(self.sim.arm_q(), self.lower,
                                                           self.upper)
            ids = [j.id for j in self.servo_map.joints]
            ids += [j.slave.id for j in self.servo_map.joints if j.slave]
        action = StopAction.HOLD if self.torque_enabled else StopAction.TORQUE_OFF
        servos = tuple(self._status(sid) for sid in ids)
        ok = tuple(s.id for s in servos if s.health is ServoHealth.OK)
        bad = tuple(s.id for s in servos if s.health is not ServoHealth.OK)
        if not ok:
            raise BusError("could not stop the simulated arm: no servo confirmed the stop")
        return StopReport(action, ok, bad, servos)

    # --- gripper ------------------------------------------------------------------------
    def _role(self, sid: int) -> str:
        for j in self.servo_map.joints:
            if j.id == sid:
                return j.name
            if j.slave and j.slave.id == sid:
                return f"{j.name} slave"
        return "gripper"

    def _status(self, sid: int) -> ServoStatus:
        if self.faults.get(sid) is FingerFault.DEAD:
            return ServoStatus(sid, self._role(sid), ServoHealth.NO_REPLY, 0,
                               f"servo ID {sid} does not answer (injected fault)")
        return ServoStatus(sid, self._role(sid), ServoHealth.OK)

    def _to_map(self, a: float) -> float:
        """A finger joint angle of the scene (rad, positive closes) in the map's frame."""
        g = self.servo_map.gripper
        s = (a - self._sim_open) / (self._sim_closed - self._sim_open)
        return g.open_rad + s * (g.closed_rad - g.open_rad)

    def _ticks(self, f: FingerServo, angle: float) -> int:
        return int(rad_to_ticks(angle, f.direction, f.zero_ticks))

    def inject(self, servo_id: int, fault: FingerFault | str) -> None:
        """Make finger servo ``servo_id`` produce ``fault`` until :meth:`clear_faults`."""
        try:
            fault = FingerFault(fault)
        except ValueError:
            known = [f.value for f in FingerFault]
            raise InvalidInput(f"unknown finger fault {fault!r}; known: {known}") from None
        ids = [f.id for f in self._fingers_of_map]
        if servo_id not in ids:
            raise InvalidInput(f"servo ID {servo_id!r} is not a finger servo; fingers: {ids}")
        self.faults[servo_id] = fault
        if fault is FingerFault.STALL:  # blocked where it is now
            k = ids.index(servo_id)
            self.sim.data.ctrl[self.sim.finger_act[k]] = np.clip(
                self.sim.data.qpos[self.sim.finger_qpos[k]], self._finger_lo[k],
                self._finger_hi[k])

    def clear_faults(self) -> None:
        """Remove every injected fault (a stalled finger moves again at its next goal)."""
        self.faults.clear()

    def read_gripper(self) -> GripperState:
        """The finger servos as :meth:`ArmDriver.read_gripper
        <optgrasp.hardware.arm.ArmDriver.read_gripper>` reads them back: angle (rad, map
        frame, from the MuJoCo finger joints), goal (ticks), torque on, health; a dead
        finger answers nothing. ``width``: the gap between the fingertips (m) as the finger
        joints stand (:func:`~optgrasp.sim.scene.finger_width`), None with a dead finger."""
        angle, goal, torque, servos = {}, {}, {}, []
        qpos = self.sim.data.qpos[self.sim.finger_qpos]
        for f, a in zip(self._fingers_of_map, qpos, strict=True):
            st = self._status(f.id)
            servos.append(st)
            if st.health is ServoHealth.OK:
                angle[f.id] = self._to_map(float(a))
                goal[f.id] = self._ticks(f, self._goal[f.id])
                torque[f.id] = self.torque_enabled
        width = finger_width(qpos) if len(angle) == len(self._fingers_of_map) else None
        return GripperState(angle, goal, torque, tuple(servos), width)

    def _fingers(self, width: float) -> GripperState:
        """Set each finger's goal to the angle of ``width`` (m) as its faults allow; the
        fingers as read back right after; GripperError when one did not take the goal."""
        a = float(np.clip(finger_angle(width), self._finger_lo.min(), self._finger_hi.max()))
        target = self._to_map(a)
        d = self.sim.data
        for k, f in enumerate(self._fingers_of_map):
            fault = self.faults.get(f.id)
            if fault in (FingerFault.DEAD, FingerFault.IGNORE_GOALS):
                continue
            self._goal[f.id] = target
            act, lo, hi = self.sim.finger_act[k], self._finger_lo[k], self._finger_hi[k]
            held = d.qpos[self.sim.finger_qpos[k]] if fault is FingerFault.STALL else a
            d.ctrl[act] = np.clip(held, lo, hi)
        state = self.read_gripper()
        wrong = [f.id for f in self._fingers_of_map if f.id in state.goal_ticks
                 and state.goal_ticks[f.id] != self._ticks(f, target)]
        if not state.ok or wrong:
            why = [] if state.ok else [", ".join(f"ID {s.id} ({s.role}) {s.health.value}"
                                                 for s in state.servos
                                                 if s.health is not ServoHealth.OK)]
            why += [f"servo ID(s) {wrong} answered but did not take the goal"] if wrong else []
            raise GripperError("gripper: " + "; ".join(why), state)
        return state

    def open_gripper(self, width: float | None = None) -> GripperState:
        """Set the fingers to ``width`` (m, default ``open_width``); they move as the physics
        is stepped. Returns the fingers as read back; GripperError when one did not take the
        goal."""
        return self._fingers(self.open_width if width is None else _width("width", width))

    def close_gripper(self) -> GripperState:
        """Set the fingers toward ``close_width``; an object between them stops them and
        is squeezed with the finger actuators' force limit. Returns the fingers as read
        back right after the command (before the physics moves them); GripperError when
        one did not take the goal."""
        return self._fingers(self.close_width)
