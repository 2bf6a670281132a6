"""Every injectable fault of the simulated chain in each phase of a pick (approach, close,
lift): the pick ends in a named state with the arm's measured state (or says it is
unknown), and no goal outside the joint limits is ever written."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from optgrasp.hardware.arm import ArmDriver
from optgrasp.hardware.bus import DynamixelBus
from optgrasp.hardware.servo_map import load_servo_map
from optgrasp.hardware.servos import rad_to_ticks
from optgrasp.hardware.sim import (
    Fault,
    ServoSpec,
    SimulatedChain,
    goals_outside_limits,
    specs_from_map,
)
from optgrasp.motion.settings import MotionSettings
from optgrasp.perception.synthetic import make_scene, place
from optgrasp.pipeline import PickReport, PickState, pick
from optgrasp.profile import JUSTINA_READY

PHASES = ("approach", "close", "lift")
ARM_SERVO, FINGERS = 5, (9, 10)     # joint 4; both finger servos
DELAY_S = 0.2                       # into the phase's motion

S = PickState
#: the final state of each (fault, phase)
EXPECTED = {
    **{(f, p): S.BUS_ERROR for f in (Fault.DROP, Fault.BAD_CHECKSUM, Fault.LATE, Fault.OVERLOAD,
                                      Fault.OVERHEATING, Fault.FREEZE)
       for p in ("approach", "lift")},
    **{(f, "close"): S.GRIPPER_FAILED for f in Fault if f is not Fault.FREEZE},
    (Fault.FREEZE, "close"): S.BUS_ERROR,
    **{(f, p): S.TRACKING_FAILED for f in (Fault.STALL, Fault.IGNORE_GOALS)
       for p in ("approach", "lift")},
}


class FaultAt:
    """An ArmDriver that injects ``fault`` into ``chain`` in one phase of the pick."""

    def __init__(self, arm: ArmDriver, chain: SimulatedChain, fault: Fault, phase: str) -> None:
        self.arm, self.chain, self.fault, self.phase = arm, chain, fault, phase
        self.closed, self.timer = False, None
        if fault is Fault.FREEZE:
            self.ids = tuple(s.id for s in chain.servos)
        else:
            self.ids = FINGERS if phase == "close" else (ARM_SERVO,)

    def __getattr__(self, name: str):
        return getattr(self.arm, name)

    def _inject(self) -> None:
        for sid in self.ids:
            self.chain.inject(sid, self.fault, 1_000_000)

    def _later(self) -> None:
        if self.timer is None:
            self.timer = threading.Timer(DELAY_S, self._inject)
            self.timer.start()

    def open_gripper(self, *args, **kwargs):
        out = self.arm.open_gripper(*args, **kwargs)
        if self.phase == "approach":
            self._later()
        return out

    def close_gripper(self, *args, **kwargs):
        if self.phase == "close":
            self._inject()
        self.closed = True
        return self.arm.close_gripper(*args, **kwargs)

    def execute_samples(self, *args, **kwargs):
        if self.phase == "lift" and self.closed:
            self._later()
        return self.arm.execute_samples(*args, **kwargs)


@pytest.fixture(scope="module")
def cloud(robot):
    objs = [place("juice box", 0.40, -0.25, 0.3), place("milk drink", 0.36, -0.45, 0.0)]
    return make_scene(objs, camera_pose=robot.camera_pose(-0.3, 0.85), rng=1).cloud


def _chain_at_ready(smap) -> SimulatedChain:
    """The chain with the arm already at the ready posture (no transit to stream)."""
    ticks = dict(zip([j.id for j in smap.joints],
                     (int(rad_to_ticks(q, j.direction, j.zero_ticks))
                      for q, j in zip(JUSTINA_READY, smap.joints, strict=True)),
                     strict=True))
    specs = [ServoSpec(s.id, s.model, ticks.get(s.id, s.position), s.drive_mode, s.master_id)
             for s in specs_from_map(smap)]
    return SimulatedChain(specs, late_s=0.3)


def run_case(robot, cloud, fault: Fault, phase: str) -> tuple[PickReport, list]:
    """One pick with ``fault`` in ``phase``: its report and the goals written outside the
    joint limits."""
    smap = load_servo_map()
    with _chain_at_ready(smap) as chain, DynamixelBus(chain.port, latency_s=0.03) as bus:
        arm = ArmDriver(bus, smap, robot.lower, robot.upper, robot.joint_names,
                        velocity_limit=robot.velocity_limit)
        arm.connect()
        drv = FaultAt(arm, chain, fault, phase)
        try:
            rep = pick(robot, cloud, driver=drv, motion_settings=MotionSettings(gripper_time=0.3))
        finally:
            if drv.timer is not None:
                drv.timer.cancel()
        outside = goals_outside_limits(chain.goal_log, smap, robot.lower, robot.upper)
        assert chain.goal_log
    return rep, outside


def arm_summary(rep: PickReport) -> str:
    """The arm's state at the end of a pick, in words (the fault matrix's column)."""
    stop = rep.stop
    action = getattr(stop, "action", stop)
    unconfirmed = getattr(stop, "unconfirmed", ())
    if rep.executions and rep.executions[-1].stop_action and action is None:
        action = rep.executions[-1].stop_action
        unconfirmed = rep.executions[-1].stop_unconfirmed
    where = "unknown (no reply)" if rep.arm_state is None else "measured"
    extra = f", unconfirmed IDs {list(unconfirmed)}" if unconfirmed else ""
    return f"{where}; stop {action}{extra}"


@pytest.mark.parametrize("phase", PHASES)
@pytest.mark.parametrize("fault", list(Fault), ids=lambda f: f.value)
def test_fault_in_each_phase_ends_safe_and_reported(robot, cloud, fault, phase):
    rep, outside = run_case(robot, cloud, fault, phase)
    assert isinstance(rep, PickReport)
    assert rep.state is EXPECTED[(fault, phase)], rep.reason
    assert outside == []
    assert rep.stop is not None or (rep.executions and rep.executions[-1].stop_action)
    if rep.state is S.GRIPPER_FAILED or rep.state is S.TRACKING_FAILED:
        assert rep.arm_state is not None  # the arm still answers: its real state is kept
        np.testing.assert_array_less(np.abs(rep.arm_state.q), 4.0)
    if fault is Fault.FREEZE:
        assert rep.arm_state is None and "its state is unknown" in rep.reason
        last = rep.stop if isinstance(rep.stop, str) else rep.stop.action
        assert last.startswith(("failed", "stop failed"))
