"""What a pick needs of an arm: the :class:`Driver` protocol, and a driver that records.

:class:`~optgrasp.hardware.arm.ArmDriver` (the servo chain, real or simulated)
and :class:`~optgrasp.sim.driver.SimArm` (the MuJoCo arm) implement it;
:class:`RecordingDriver` is an ideal arm that follows every sample exactly and
keeps each command, for tests and dry runs that must see what would be sent.
Joint values in rad, in the servo map's joint order.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from optgrasp.errors import InvalidInput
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
)
from optgrasp.hardware.servo_map import ServoMap, gripper_angle, load_servo_map
from optgrasp.hardware.servos import rad_to_ticks


@runtime_checkable
class Driver(Protocol):
    """An arm a pick can run on: measured state, streamed samples, gripper, stop."""

    servo_map: ServoMap

    def read_state(self) -> ArmState: ...

    def execute_samples(self, t: ArrayLike, q: ArrayLike, qd: ArrayLike | None = None, *,
                        rate_hz: float = 100.0) -> ExecutionReport: ...

    def open_gripper(self, width: float | None = None) -> GripperState:
        """Open the fingers, to ``width`` (m between the fingertips) when given."""
        ...

    def close_gripper(self) -> GripperState: ...

    def read_gripper(self) -> GripperState: ...

    def wait(self, seconds: float) -> None: ...

    def stop(self, *, torque_off: bool = True) -> StopReport: ...


@dataclass(frozen=True)
class Command:
    """One call a :class:`RecordingDriver` took: ``kind`` ("execute", "open_gripper",
    "close_gripper", "wait", "stop") and what came with it."""

    kind: str
    data: Any = None


class RecordingDriver:
    """An ideal arm: every streamed sample is reached exactly and at once, the fingers
    reach their goal during the next :meth:`wait`, and every command is kept in
    :attr:`commands` in order.

    ``q0`` is the starting configuration (rad, within ``lower``/``upper``). Streaming
    refuses samples outside the limits or a first sample further than
    ``START_TOLERANCE`` from the arm, as the real drivers do."""

    def __init__(self, lower: ArrayLike, upper: ArrayLike, q0: ArrayLike | None = None,
                 servo_map: ServoMap | None = None) -> None:
        self.servo_map = load_servo_map() if servo_map is None else servo_map
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        if self.lower.shape != (len(self.servo_map.joints),) or self.upper.shape != \
                self.lower.shape:
            raise InvalidInput(f"lower and upper must have one value per joint of the servo "
                               f"map ({len(self.servo_map.joints)}), got {self.lower.shape} "
                               f"and {self.upper.shape}")
        self.joint_names = tuple(j.name for j in self.servo_map.joints)
        start = 0.5 * (self.lower + self.upper) if q0 is None else q0
        self.q = check_q(start, self.lower, self.upper, self.joint_names, "q0")
        g = self.servo_map.gripper
        self.finger = {f.id: g.open_rad for f in g.servos} if g else {}
        self.finger_goal = dict(self.finger)
        self.commands: list[Command] = []

    def read_state(self) -> ArmState:
        n = self.q.shape[0]
        return ArmState(time.monotonic(), self.q.copy(), np.zeros(n), np.zeros(n), {})

    def execute_samples(self, t: ArrayLike, q: ArrayLike, qd: ArrayLike | None = None, *,
                        rate_hz: float = 100.0,
                        start_tolerance: float = START_TOLERANCE) -> ExecutionReport:
        """Take the samples (validated like the real drivers) and end at the last one."""
        rate = check_rate(rate_hz)
        t, q, qd = check_samples(t, q, qd, self.lower, self.upper, self.joint_names)
        gap = np.abs(q[0] - self.q)
        if np.any(gap > start_tolerance):
            i = int(np.argmax(gap))
            raise InvalidInput(f"the first sample is {gap[i]:.3f} rad from the measured "
                               f"position of joint {self.joint_names[i]} (tolerance "
                               f"{start_tolerance} rad)")
        self.commands.append(Command("execute", (t, q)))
        self.q = q[-1].copy()
        zero = np.zeros(q.shape[1])
        duration = float(t[-1] - t[0])
        return ExecutionReport(ExecutionStatus.COMPLETED, None, None, rate, len(t), len(t),
                               duration, rate, 0, 0.0, 1.0 / rate, 1.0 / rate, zero, zero,
                               self._joint_statuses())

    def _joint_statuses(self) -> tuple[ServoStatus, ...]:
        return tuple(ServoStatus(j.id, j.name, ServoHealth.OK) for j in self.servo_map.joints)

    def read_gripper(self) -> GripperState:
        g = self.servo_map.gripper
        if g is None:
            raise InvalidInput(f"the servo map {self.servo_map.source} has no gripper")
        goals = {f.id: int(rad_to_ticks(self.finger_goal[f.id], f.direction, f.zero_ticks))
                 for f in g.servos}
        return GripperState(dict(self.finger), goals, {sid: True for sid in self.finger},
                            tuple(ServoStatus(f.id, "gripper", ServoHealth.OK)
                                  for f in g.servos))

    def _finger_goal(self, kind: str, angle: float) -> GripperState:
        self.commands.append(Command(kind, angle))
        self.finger_goal = {sid: angle for sid in self.finger}
        return self.read_gripper()

    def open_gripper(self, width: float | None = None) -> GripperState:
        """Send the fingers toward the map's ``open_rad``, or toward ``width`` (m between the
        fingertips, up to :data:`~optgrasp.hardware.servo_map.GRIPPER_MAX_WIDTH`, the angle as
        the servo chain's driver maps it); they read back as they are. The command is
        recorded with the angle (rad)."""
        g = self.servo_map.gripper
        return self._finger_goal("open_gripper", g.open_rad if width is None
                                 else gripper_angle(g, width))

    def close_gripper(self) -> GripperState:
        """Send the fingers toward the map's ``closed_rad``; they read back as they are."""
        return self._finger_goal("close_gripper", self.servo_map.gripper.closed_rad)

    def wait(self, seconds: float) -> None:
        """Record the wait (nothing sleeps), in which the fingers reach their goal;
        InvalidInput unless ``seconds`` >= 0 is finite."""
        self.commands.append(Command("wait", check_duration(seconds)))
        self.finger = dict(self.finger_goal)

    def stop(self, *, torque_off: bool = True) -> StopReport:
        action = StopAction.TORQUE_OFF if torque_off else StopAction.HOLD
        self.commands.append(Command("stop", action))
        servos = self._joint_statuses()
        return StopReport(action, tuple(s.id for s in servos), (), servos)

    def kinds(self) -> list[str]:
        """The kinds of the recorded commands, in order."""
        return [c.kind for c in self.commands]
