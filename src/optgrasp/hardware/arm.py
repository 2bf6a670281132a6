"""ArmDriver: an arm of Dynamixel MX servos described by a servo map, on one bus.

Joint limits come from the robot model (``lower``, ``upper`` in rad, one per
joint name); the driver never clamps a goal: anything outside the limits
is refused before a byte is sent. Every goal of a cycle goes out in one
sync-write packet and the state comes back in one bulk read.
"""

from __future__ import annotations

import logging
import math
import numbers
import time
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgrasp.errors import BusError, BusTimeout, InvalidInput, ServoError
from optgrasp.hardware.bus import DynamixelBus
from optgrasp.hardware.samples import (
    START_TOLERANCE,
    ArmState,
    ExecutionReport,
    ExecutionStatus,
    GripperState,
    SampledTrajectory,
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
from optgrasp.hardware.servo_map import JointServo, ServoMap, gripper_angle
from optgrasp.hardware.servos import (
    DRIVE_MODE_REVERSE,
    DRIVE_MODE_SLAVE,
    RAD_PER_TICK,
    fraction_to_torque_limit,
    get_model,
    load_to_fraction,
    model_name,
    rad_to_ticks,
    shared_register,
    speed_to_rad_s,
    ticks_to_rad,
)

log = logging.getLogger(__name__)

A_MODEL = shared_register("model_number").address
A_RETURN_DELAY = shared_register("return_delay_time").address
A_CW_LIMIT = shared_register("cw_angle_limit").address  # read with the CCW limit after it
A_DRIVE_MODE = shared_register("drive_mode").address
A_TORQUE_ENABLE = shared_register("torque_enable").address
A_GOAL = shared_register("goal_position").address
A_TORQUE_LIMIT = shared_register("torque_limit").address
A_PRESENT = shared_register("present_position").address  # read with speed and load after it
STOP_ACTIONS = (StopAction.HOLD.value, StopAction.TORQUE_OFF.value)
#: bytes 24 (torque enable) .. 37 (present position) of the MX control table
_PROBE_LEN = 14
#: default bound (rad) of how far a joint may lag its goals while streaming
MAX_FOLLOWING_ERROR = 0.3


class ServoConfigError(InvalidInput):
    """The servos on the bus do not match the servo map or the joint limits."""


class GripperError(BusError):
    """A finger servo did not take its goal: no reply or error bits on the read-back
    (``state`` is the gripper as read back)."""

    def __init__(self, message: str, state: GripperState) -> None:
        super().__init__(message)
        self.state = state


class _Behind(Exception):
    """A joint lagged its goals beyond the bound while streaming."""


class ArmDriver:
    """Drive the joints of ``servo_map`` on ``bus`` within ``[lower, upper]`` (rad).

    ``joint_names`` gives the order of ``lower``/``upper`` and of every q
    (default: the servo map's order); ``velocity_limit`` (rad/s, optional)
    bounds streamed trajectories. ``on_error`` is what :meth:`execute`
    does after a bus or servo error: ``"hold"`` (goal = measured position)
    or ``"torque_off"``. ``max_following_error`` (rad, None: unbounded) is how far
    a joint may lie outside its last two goals while streaming before the run is
    stopped as a tracking error (a stalled servo, or one that ignores its goals).
    """

    def __init__(self, bus: DynamixelBus, servo_map: ServoMap, lower: ArrayLike, upper: ArrayLike,
                 joint_names: Sequence[str] | None = None, *,
                 velocity_limit: ArrayLike | None = None, on_error: str = "hold",
                 max_following_error: float | None = MAX_FOLLOWING_ERROR) -> None:
        names = tuple(joint_names) if joint_names is not None else servo_map.joint_names
        by_name = {j.name: j for j in servo_map.joints}
        unknown = [n for n in names if n not in by_name]
        if unknown or len(names) != len(by_name):
            raise InvalidInput(
                f"joint names {list(names)} do not match the servo map's {list(by_name)} "
                f"({servo_map.source})"
            )
        lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        for what, arr in (("lower", lo), ("upper", hi)):
            if arr.shape != (len(names),) or not np.all(np.isfinite(arr)):
                raise InvalidInput(f"{what} must be {len(names)} finite values (rad), got {arr!r}")
        if np.any(lo >= hi):
            i = int(np.flatnonzero(lo >= hi)[0])
            raise InvalidInput(f"joint {names[i]}: lower {lo[i]} must be below upper {hi[i]}")
        if on_error not in STOP_ACTIONS:
            raise InvalidInput(f"on_error must be one of {STOP_ACTIONS}, got {on_error!r}")
        self.velocity_limit = None
        if velocity_limit is not None:
            vl = np.asarray(velocity_limit, dtype=float)
            if vl.shape != lo.shape or not np.all(vl > 0):
                raise InvalidInput(
                    f"velocity_limit must be {len(names)} positive values (rad/s), got {vl!r}"
                )
            self.velocity_limit = vl
        if max_following_error is not None:
            ok = isinstance(max_following_error, numbers.Real) and not isinstance(
                max_following_error, bool)
            if not ok or not 0 < max_following_error < math.inf:
                raise InvalidInput("max_following_error must be a positive finite angle (rad) "
                                   f"or None, got {max_following_error!r}")
            max_following_error = float(max_following_error)
        self.max_following_error = max_following_error
        self.bus, self.servo_map, self.on_error = bus, servo_map, on_error
        self.joint_names = names
        self.lower, self.upper = lo, hi
        self.joints: tuple[JointServo, ...] = tuple(by_name[n] for n in names)
        self._ids = [j.id for j in self.joints]
        self._dir = np.array([j.direction for j in self.joints], dtype=float)
        self._zero = np.array([j.zero_ticks for j in self.joints], dtype=float)
        self._slaves = [j.slave for j in self.joints if j.slave]
        self._state_ids = self._ids + [s.id for s in self._slaves]
        self._connected = False
        self.last_state: ArmState | None = None

    # --- connection ------------------------------------------------------------------
    def _role(self, servo_id: int) -> str:
        for j in self.joints:
            if j.id == servo_id:
                return j.name
            if j.slave and j.slave.id == servo_id:
                return f"{j.name} slave"
        return "gripper"

    def connect(self, *, enable_torque: bool = True) -> None:
        """Check the chain against the servo map and the limits, then enable torque.

        Pings every ID, checks each model number and the drive modes of
        master/slave pairs, sets the return delay of the map, and refuses to
        start unless the EEPROM angle limits cover ``[lower, upper]``.
        """
        models = self.servo_map.models()
        for sid, model in models.items():
            try:
                self.bus.ping(sid)
            except BusTimeout as exc:
                raise BusTimeout(sid, exc.timeout_s,
                                 f"no servo answering at ID {sid} ({self._role(sid)}, {model}) "
                                 f"on {self.bus.port}") from None
            number = self.bus.read_int(sid, A_MODEL, 2)
            if number != get_model(model).model_number:
                raise ServoConfigError(
                    f"servo ID {sid} ({self._role(sid)}) is a {model_name(number)} (model number "
                    f"{number}), the servo map {self.servo_map.source} says {model}"
                )
        for j in self.joints:
            if j.slave:
                self._check_pair(j)
        self._check_angle_limits()
        self._check_gripper_limits()
        delay = self.servo_map.return_delay_us // 2
        for sid in models:
            if self.bus.read_int(sid, A_RETURN_DELAY, 1) != delay:
                log.info("setting return delay of servo ID %d to %d us", sid, 2 * delay)
                self.bus.write_int(sid, A_RETURN_DELAY, 1, delay)
        if enable_torque:
            self._send_ticks(self._hold_ticks(self.read_state().q))
            self.bus.sync_write(A_TORQUE_ENABLE, 1, {sid: b"\x01" for sid in self._state_ids})
        self._connected = True

    def _hold_ticks(self, q: NDArray[np.float64]) -> NDArray[np.int64]:
        """Goal ticks holding the arm where it is; refuses a joint outside its limits
        by more than a tick (torque would make it jump)."""
        out = (q < self.lower - RAD_PER_TICK) | (q > self.upper + RAD_PER_TICK)
        if out.any():
            i = int(np.flatnonzero(out)[0])
            raise ServoConfigError(
                f"joint {self.joint_names[i]} is at {q[i]:.4f} rad, outside its limits "
                f"[{self.lower[i]:.4f}, {self.upper[i]:.4f}]: move it inside before enabling torque"
            )
        return rad_to_ticks(np.clip(q, self.lower, self.upper), self._dir, self._zero)

    def _check_pair(self, j: JointServo) -> None:
        assert j.slave is not None
        master_mode = self.bus.read_int(j.id, A_DRIVE_MODE, 1)
        slave_mode = self.bus.read_int(j.slave.id, A_DRIVE_MODE, 1)
        if master_mode & DRIVE_MODE_SLAVE:
            raise ServoConfigError(
                f"{j.name}: master ID {j.id} is in slave drive mode ({master_mode:#04x})"
            )
        want = DRIVE_MODE_SLAVE | (DRIVE_MODE_REVERSE if j.slave.reverse else 0)
        if slave_mode & (DRIVE_MODE_SLAVE | DRIVE_MODE_REVERSE) != want:
            raise ServoConfigError(
                f"{j.name}: slave ID {j.slave.id} has drive mode {slave_mode:#04x}, "
                f"expected {want:#04x} "
                f"(slave{', reverse' if j.slave.reverse else ''})"
            )

    def _check_angle_limits(self) -> None:
        tol = 0.5 * RAD_PER_TICK
        for i, j in enumerate(self.joints):
            raw = self.bus.read(j.id, A_CW_LIMIT, 4)
            cw, ccw = int.from_bytes(raw[:2], "little"), int.from_bytes(raw[2:], "little")
            if cw == 0 and ccw == 0:
                raise ServoConfigError(
                    f"{j.name}: servo ID {j.id} is in wheel mode (both angle limits 0)"
                )
            a, b = ticks_to_rad([cw, ccw], j.direction, j.zero_ticks)
            lo, hi = min(a, b), max(a, b)
            if lo > self.lower[i] + tol or hi < self.upper[i] - tol:
                raise ServoConfigError(
                    f"{j.name}: EEPROM angle limits of servo ID {j.id} (ticks {cw}..{ccw} = "
                    f"[{lo:.4f}, {hi:.4f}] rad) do not cover the joint limits "
                    f"[{self.lower[i]:.4f}, {self.upper[i]:.4f}] rad"
                )

    def _check_gripper_limits(self) -> None:
        g = self.servo_map.gripper
        for f in g.servos if g else ():
            raw = self.bus.read(f.id, A_CW_LIMIT, 4)
            cw, ccw = int.from_bytes(raw[:2], "little"), int.from_bytes(raw[2:], "little")
            for what, angle in (("open_rad", g.open_rad), ("closed_rad", g.closed_rad)):
                tick = int(rad_to_ticks(angle, f.direction, f.zero_ticks))
                if (cw or ccw) and not cw <= tick <= ccw:
                    raise ServoConfigError(
                        f"gripper {f.name}: {what} = {angle} rad is tick {tick}, "
                        f"outside the EEPROM angle limits {cw}..{ccw} of servo ID {f.id}"
                    )

    def _require_connected(self) -> None:
        if not self._connected:
            raise BusError("ArmDriver is not connected: call connect() first")

    # --- single cycles ----------------------------------------------------------------
    def send(self, q: ArrayLike) -> None:
        """Send goal positions ``q`` (rad, joint order) in one sync-write packet.

        Raises InvalidInput, with nothing sent, if any value is outside the limits.
        """
        self._require_connected()
        q = check_q(q, self.lower, self.upper, self.joint_names)
        self._send_ticks(rad_to_ticks(q, self._dir, self._zero))

    def _send_ticks(self, ticks: NDArray[np.int64]) -> None:
        goals = {sid: int(t).to_bytes(2, "little") for sid, t in zip(self._ids, ticks, strict=True)}
        self.bus.sync_write(A_GOAL, 2, goals)

    def read_state(self) -> ArmState:
        """Positions, speeds and loads of every joint (and slave loads), in one bulk read."""
        raw = self.bus.bulk_read([(sid, A_PRESENT, 6) for sid in self._state_ids])
        vals = np.array([[int.from_bytes(raw[s][k:k + 2], "little") for k in (0, 2, 4)]
                         for s in self._ids], dtype=np.int64)
        slave_load = {s.id: float(load_to_fraction(int.from_bytes(raw[s.id][4:6], "little")))
                      for s in self._slaves}
        state = ArmState(
            time_s=time.monotonic(),
            q=ticks_to_rad(vals[:, 0], self._dir, self._zero),
            qd=speed_to_rad_s(vals[:, 1], self._dir),
            load=load_to_fraction(vals[:, 2], self._dir),
            slave_load=slave_load,
        )
        self.last_state = state
        return state

    # --- streaming ----------------------------------------------------------------------
    def execute(self, trajectory: SampledTrajectory, rate_hz: float = 100.0, *,
                on_error: str | None = None,
                start_tolerance: float = START_TOLERANCE) -> ExecutionReport:
        """Stream ``trajectory.sample(1 / rate_hz)`` to the arm; see :meth:`execute_samples`."""
        rate = check_rate(rate_hz)
        t, q, qd = trajectory.sample(1.0 / rate)
        return self.execute_samples(t, q, qd, on_error=on_error, rate_hz=rate,
                                    start_tolerance=start_tolerance)

    def execute_samples(self, t: ArrayLike, q: ArrayLike, qd: ArrayLike | None = None, *,
                        on_error: str | None = None, rate_hz: float | None = None,
                        start_tolerance: float = START_TOLERANCE) -> ExecutionReport:
        """Stream joint samples ``q[k]`` (rad) at times ``t[k]`` (s, strictly increasing).

        The whole trajectory is validated first (shapes, NaN, time steps, limits,
        speeds against ``velocity_limit`` if given, and
        a first sample within ``start_tolerance`` rad of the measured position);
        then each cycle sends one goal packet at its time and reads the state.
        On a bus or servo error the arm is stopped (``on_error``) and the report says so.
        """
        self._require_connected()
        action = self.on_error if on_error is None else on_error
        if action not in STOP_ACTIONS:
            raise InvalidInput(f"on_error must be one of {STOP_ACTIONS}, got {action!r}")
        t, q, qd = check_samples(t, q, qd, self.lower, self.upper, self.joint_names)
        if self.velocity_limit is not None:
            check_speed(t, q, qd, self.velocity_limit, self.joint_names)
        ticks = rad_to_ticks(q, self._dir, self._zero)
        n, nq = q.shape
        if rate_hz is None:
            rate_hz = 1.0 / float(np.median(np.diff(t))) if n > 1 else 0.0
        run = _Run(n, nq)
        try:
            gap = np.abs(self.read_state().q - q[0])
        except BusError as exc:
            run.fail(exc)
        else:
            if np.any(gap > start_tolerance):
                i = int(np.argmax(gap))
                raise InvalidInput(
                    f"trajectory starts {gap[i]:.4f} rad away from the measured position of joint "
                    f"{self.joint_names[i]} (tolerance {start_tolerance} rad)"
                )
            try:
                self._stream(t - t[0], ticks, q, run)
            except BusError as exc:
                run.fail(exc)
            except _Behind as exc:
                run.status, run.error, run.behind = (ExecutionStatus.TRACKING_ERROR, exc.args[0],
                                                     exc.args[1])
            except BaseException:
                self._safe_stop(action)
                raise
        if run.status is ExecutionStatus.COMPLETED:
            servos = tuple(ServoStatus(sid, self._role(sid), ServoHealth.OK)
                           for sid in self._state_ids)
            return run.report(float(rate_hz), None, servos, ())
        log.warning("execution stopped after %d of %d samples: %s", run.sent, n, run.error)
        stop = self._safe_stop(action)
        servos = tuple(
            ServoStatus(st.id, st.role, ServoHealth.BEHIND, st.error_flags, run.error or "")
            if st.id == run.behind and st.health is ServoHealth.OK else st
            for st in stop.servos)
        return run.report(float(rate_hz), stop.action, servos, stop.unconfirmed)

    def _stream(self, rel: NDArray[np.float64], ticks: NDArray[np.int64], q: NDArray[np.float64],
                run: _Run) -> None:
        start = run.start = time.monotonic()
        n = len(rel)
        for k in range(n):
            target = start + rel[k]
            _sleep_until(target)
            began = time.monotonic()
            run.lateness = max(run.lateness, began - target)
            self._send_ticks(ticks[k])
            run.sent += 1
            state = self.read_state()
            done = time.monotonic()
            run.cycles[k] = done - began
            run.ferr[k] = state.q - q[k]
            run.completed += 1
            self._check_lag(state.q, q[max(k - 1, 0)], q[k])
            if k + 1 < n and done > start + rel[k + 1]:
                run.misses += 1

    def _check_lag(self, measured: NDArray[np.float64], prev: NDArray[np.float64],
                   goal: NDArray[np.float64]) -> None:
        """Raise _Behind when a joint lies further than the bound outside its last two goals."""
        if self.max_following_error is None:
            return
        lag = np.maximum(np.minimum(prev, goal) - measured, measured - np.maximum(prev, goal))
        if np.any(lag > self.max_following_error):
            i = int(np.argmax(lag))
            sid = self._ids[i]
            raise _Behind(
                f"joint {self.joint_names[i]} (servo ID {sid}) is {lag[i]:.3f} rad behind its "
                f"goal (bound {self.max_following_error} rad): the servo stalls or ignores its "
                "goals", sid)

    # --- stopping and reading back ---------------------------------------------------------
    def _probe(self, sid: int) -> tuple[ServoStatus, bytes | None]:
        """Read one servo's torque, goal and position block (one retry)."""
        try:
            raw = self.bus.read(sid, A_TORQUE_ENABLE, _PROBE_LEN, retries=1)
        except ServoError as exc:
            return ServoStatus(sid, self._role(sid), ServoHealth.ERROR, exc.flags, str(exc)), None
        except BusTimeout as exc:
            return ServoStatus(sid, self._role(sid), ServoHealth.NO_REPLY, 0, str(exc)), None
        return ServoStatus(sid, self._role(sid), ServoHealth.OK), raw

    def _confirm(self, ids: Sequence[int], action: str,
                 goals: dict[int, int] | None = None) -> StopReport:
        """Read every servo of ``ids`` back after a stop: confirmed when it answered without
        error bits and shows torque off (``torque_off``) or torque on with the hold goal."""
        statuses, ok, bad = [], [], []
        for sid in ids:
            st, raw = self._probe(sid)
            good = raw is not None
            if good and action == StopAction.TORQUE_OFF:
                good = raw[0] == 0
            elif good:
                goal = int.from_bytes(raw[6:8], "little")
                good = raw[0] == 1 and (goals is None or sid not in goals or goal == goals[sid])
            if raw is not None and not good:
                st = ServoStatus(sid, st.role, ServoHealth.OK, 0,
                                 f"answered, but did not take the {action}")
            statuses.append(st)
            (ok if good else bad).append(sid)
        return StopReport(StopAction(action) if ok else StopAction.FAILED, tuple(ok), tuple(bad),
                          tuple(statuses))

    def _safe_stop(self, action: str) -> StopReport:
        """Stop after an error: hold at the measured position (clipped into the limits), or
        torque off, and read every servo back; torque off when no servo confirmed the hold;
        action ``"failed"`` when none confirmed either."""
        if action == "hold":
            try:
                state = self.read_state()
            except BusError:
                state = self.last_state
            if state is not None:
                q = np.clip(state.q, self.lower, self.upper)
                ticks = rad_to_ticks(q, self._dir, self._zero)
                try:
                    self._send_ticks(ticks)
                    rep = self._confirm(self._state_ids, "hold",
                                        {sid: int(t) for sid, t in
                                         zip(self._ids, ticks, strict=True)})
                    if rep.confirmed:
                        return rep
                except BusError:
                    pass
        try:
            self._torque_off(self._state_ids)
            return self._confirm(self._state_ids, "torque_off")
        except BusError as exc:
            return StopReport(StopAction.FAILED, (), tuple(self._state_ids), tuple(
                ServoStatus(sid, self._role(sid), ServoHealth.UNKNOWN, 0, str(exc))
                for sid in self._state_ids))

    def _torque_off(self, ids: Sequence[int]) -> None:
        try:
            self.bus.sync_write(A_TORQUE_ENABLE, 1, {sid: b"\x00" for sid in ids})
        except BusError as exc:
            log.error("torque off failed: %s", exc)
            raise

    def stop(self, *, torque_off: bool = True) -> StopReport:
        """Emergency stop: torque off on every servo (one packet), or with
        ``torque_off=False`` hold every joint at its measured position; then every servo is
        read back. Returns which servos confirmed the stop; raises BusError when none did."""
        if torque_off:
            ids = list(self.servo_map.models())
            self._torque_off(ids)
            rep = self._confirm(ids, "torque_off")
        else:
            rep = self._safe_stop("hold")
        if rep.action is StopAction.FAILED:
            raise BusError(f"could not stop the arm: no servo on {self.bus.port} confirmed the "
                           f"stop ({_health_summary(rep.servos)})")
        if rep.unconfirmed:
            log.error("stop not confirmed by servo ID(s) %s", list(rep.unconfirmed))
        return rep

    def wait(self, seconds: float) -> None:
        """Let ``seconds`` (s, wall clock) pass with every goal held, e.g. while the
        gripper closes."""
        time.sleep(check_duration(seconds))

    # --- gripper ----------------------------------------------------------------------------
    def _gripper(self, angle: float, torque_limit: float | None) -> GripperState:
        self._require_connected()
        g = self.servo_map.gripper
        if g is None:
            raise InvalidInput(f"the servo map {self.servo_map.source} has no gripper")
        limit = fraction_to_torque_limit(g.torque_limit if torque_limit is None else torque_limit)
        goals = {f.id: int(rad_to_ticks(angle, f.direction, f.zero_ticks)).to_bytes(2, "little")
                 for f in g.servos}
        limits = {f.id: limit.to_bytes(2, "little") for f in g.servos}
        self.bus.sync_write(A_TORQUE_LIMIT, 2, limits)
        self.bus.sync_write(A_GOAL, 2, goals)
        state = self.read_gripper()
        wrong = [f.id for f in g.servos if state.angle.get(f.id) is not None
                 and int.from_bytes(goals[f.id], "little") != state.goal_ticks[f.id]]
        if not state.ok or wrong:
            why = [] if state.ok else [_health_summary(state.servos)]
            why += [f"servo ID(s) {wrong} answered but did not take the goal"] if wrong else []
            raise GripperError("gripper: " + "; ".join(why), state)
        return state

    def read_gripper(self) -> GripperState:
        """The finger servos read back one by one: angle (rad), torque on, health."""
        g = self.servo_map.gripper
        if g is None:
            raise InvalidInput(f"the servo map {self.servo_map.source} has no gripper")
        angle, torque, goal, servos = {}, {}, {}, []
        for f in g.servos:
            st, raw = self._probe(f.id)
            servos.append(st)
            if raw is not None:
                torque[f.id] = bool(raw[0])
                goal[f.id] = int.from_bytes(raw[6:8], "little")
                angle[f.id] = float(ticks_to_rad(int.from_bytes(raw[12:14], "little"),
                                                 f.direction, f.zero_ticks))
        return GripperState(angle, goal, torque, tuple(servos))

    def open_gripper(self, torque_limit: float | None = None,
                     width: float | None = None) -> GripperState:
        """Open the fingers to the map's ``open_rad``, or to ``width`` (m between the
        fingertips, 0..:data:`GRIPPER_MAX_WIDTH`; the angle linear between ``closed_rad`` at
        0 and ``open_rad`` at the maximum, ASSUMED as the map's angles are); torque limit as
        for :meth:`close_gripper`. Returns the fingers as read back; GripperError when one
        did not take the goal."""
        g = self.servo_map.gripper
        if width is None or g is None:
            return self._gripper(g.open_rad if g else 0.0, torque_limit)
        return self._gripper(gripper_angle(g, width), torque_limit)

    def close_gripper(self, torque_limit: float | None = None) -> GripperState:
        """Close the fingers toward ``closed_rad``; the torque limit (fraction of the
        maximum, default the map's) sets the grip force. Returns the fingers as read back
        right after the command; GripperError when one did not take the goal."""
        g = self.servo_map.gripper
        return self._gripper(g.closed_rad if g else 0.0, torque_limit)


def _health_summary(servos: Sequence[ServoStatus]) -> str:
    bad = [f"ID {s.id} ({s.role}) {s.health.value}" for s in servos
           if s.health is not ServoHealth.OK or s.detail]
    return ", ".join(bad) or "every servo answered"


def _sleep_until(target: float) -> None:
    """Sleep until the monotonic time ``target``, spinning the last fraction of a millisecond."""
    while True:
        remaining = target - time.monotonic()
        if remaining <= 0:
            return
        if remaining > 3e-4:
            time.sleep(remaining - 2e-4)


class _Run:
    """Counters of one streamed execution."""

    def __init__(self, n: int, nq: int) -> None:
        self.n, self.nq = n, nq
        self.cycles, self.ferr = np.zeros(n), np.zeros((n, nq))
        self.sent = self.completed = self.misses = 0
        self.lateness = 0.0
        self.start = time.monotonic()
        self.status, self.error = ExecutionStatus.COMPLETED, None
        self.behind: int | None = None

    def fail(self, exc: BusError) -> None:
        self.status = (ExecutionStatus.SERVO_ERROR if isinstance(exc, ServoError)
                       else ExecutionStatus.BUS_ERROR)
        self.error = str(exc)

    def report(self, rate_hz: float, stopped: str | None, servos: tuple[ServoStatus, ...],
               unconfirmed: tuple[int, ...]) -> ExecutionReport:
        duration = time.monotonic() - self.start
        k = self.completed
        span, cyc = self.ferr[:k], self.cycles[:k]
        return ExecutionReport(
            status=self.status, error=self.error, stop_action=stopped, rate_hz=rate_hz,
            n_samples=self.n, n_sent=self.sent, duration_s=duration,
            achieved_rate_hz=(self.sent - 1) / duration if self.sent > 1 and duration > 0 else 0.0,
            deadline_misses=self.misses, max_lateness_s=float(self.lateness),
            cycle_median_s=float(np.median(cyc)) if k else 0.0,
            cycle_p95_s=float(np.percentile(cyc, 95)) if k else 0.0,
            following_error_max=np.abs(span).max(axis=0) if k else np.zeros(self.nq),
            following_error_rms=np.sqrt((span**2).mean(axis=0)) if k else np.zeros(self.nq),
            servos=servos, stop_unconfirmed=unconfirmed,
        )
