"""One grasp trial in physics: place, capture, plan, execute, close, lift, hold, judge.

The trajectory's samples (100 Hz by default) are the position actuators' set
points, held between samples as a servo bus would; the physics steps at the
scene's timestep in between. The gripper commands of the trajectory's
segments drive the finger actuators. Success (the experiment's criterion): at
the end of the hold the object's bottom is at least ``min_lift`` m above the
table top and both fingers touch it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgrasp.errors import InvalidInput
from optgrasp.sim.camera import DEFAULT_TILT, Kinect
from optgrasp.sim.plan import STRATEGIES, PickPlan, plan_pick
from optgrasp.sim.scene import SimScene, finger_angle, place_object, reset

#: the arm's starting posture: hanging at rest (rad)
Q_REST = np.zeros(7)


@dataclass(frozen=True)
class TrialResult:
    """Outcome of one trial. ``status``: "lifted" (success), "dropped" (executed, object
    not held at the end), or the planning failure ("no_table", "no_object",
    "unreachable", "trajectory_invalid"). ``lift`` (m) is the object's final rise
    above where it stood, ``fingers_touching`` how many fingers touch it, ``track_error``
    the largest joint tracking error (rad) during the moves; times in s (planning,
    simulated, wall clock of the physics)."""

    object_name: str
    strategy: str
    x: float
    y: float
    yaw: float
    success: bool
    status: str
    reason: str
    lift: float
    fingers_touching: int
    track_error: float
    plan_time_s: float
    sim_time_s: float
    physics_time_s: float


@dataclass(frozen=True)
class TrialSettings:
    """``rate_hz`` of the set points; ``hold_s`` after the motion; ``min_lift`` (m) for
    success; ``settle_s`` of physics before the capture; head ``pan``/``tilt`` (rad)."""

    rate_hz: float = 100.0
    hold_s: float = 1.0
    min_lift: float = 0.05
    settle_s: float = 0.05
    pan: float = 0.0
    tilt: float = DEFAULT_TILT

    def __post_init__(self) -> None:
        for name in ("rate_hz", "hold_s", "min_lift", "settle_s", "pan", "tilt"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InvalidInput(f"TrialSettings.{name} must be a finite number, got {v!r}")
        if self.rate_hz <= 0:
            raise InvalidInput(f"TrialSettings.rate_hz must be > 0, got {self.rate_hz!r}")
        for name in ("hold_s", "min_lift", "settle_s"):
            if getattr(self, name) < 0:
                raise InvalidInput(f"TrialSettings.{name} must be >= 0, got {getattr(self, name)!r}")


class _Executor:
    """Feeds set points to the actuators and steps the physics."""

    def __init__(self, sim: SimScene, rate_hz: float):
        self.sim = sim
        self.substeps = max(1, round(1.0 / (rate_hz * sim.model.opt.timestep)))
        self.dt = self.substeps * sim.model.opt.timestep
        self.lo = sim.model.jnt_range[sim.model.actuator_trnid[sim.finger_act, 0], 0]
        self.hi = sim.model.jnt_range[sim.model.actuator_trnid[sim.finger_act, 0], 1]
        self.track_error = 0.0

    def step(self, q: ArrayLike | None = None) -> None:
        if q is not None:
            self.sim.data.ctrl[self.sim.arm_act] = q
            self.track_error = max(self.track_error,
                                   float(np.abs(self.sim.arm_q() - np.asarray(q)).max()))
        for _ in range(self.substeps):
            mujoco.mj_step(self.sim.model, self.sim.data)

    def wait(self, seconds: float) -> None:
        for _ in range(int(math.ceil(seconds / self.dt))):
            self.step()

    def gripper(self, width: float) -> None:
        a = finger_angle(min(max(width, 0.0), 0.10))
        self.sim.data.ctrl[self.sim.finger_act] = np.clip(a, self.lo, self.hi)

    def run(self, trajectory) -> None:
        for seg in trajectory.segments:
            if seg.gripper is not None:
                self.gripper(seg.gripper.width)
            if seg.is_hold or seg.duration <= 0.0:
                self.wait(seg.duration)
                continue
            n = max(int(math.ceil(seg.duration / self.dt)), 1)
            q = seg.states(np.linspace(0.0, seg.duration, n + 1))[0]
            for qi in q[1:]:
                self.step(qi)


def fingers_touching(sim: SimScene) -> int:
    """How many finger bodies are in contact with the object now."""
    m, d = sim.model, sim.data
    fingers = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n)
               for n in ("right_finger_a", "right_finger_b")}
    touching = set()
    for c in d.contact[:d.ncon]:
        b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
        if b1 == sim.object_body and b2 in fingers:
            touching.add(b2)
        elif b2 == sim.object_body and b1 in fingers:
            touching.add(b1)
    return len(touching)


def run_trial(robot, sim: SimScene, camera: Kinect, strategy: str, x: float, y: float,
              yaw: float, seed: int = 0, settings: TrialSettings = TrialSettings(),
              pick_options: dict | None = None) -> TrialResult:
    """One trial of ``strategy`` on the scene's object placed at (x, y) (m, base frame) with
    ``yaw`` (rad); ``seed`` draws the depth noise; ``pick_options`` go to
    :func:`~optgrasp.sim.plan.plan_pick`."""
    if strategy not in STRATEGIES:
        raise InvalidInput(f"strategy must be one of {STRATEGIES}, got {strategy!r}")
    if camera.sim is not sim:
        raise InvalidInput("camera belongs to another scene")
    place_object(sim, x, y, yaw)
    reset(sim, Q_REST)
    camera.look(settings.pan, settings.tilt)
    ex = _Executor(sim, settings.rate_hz)
    ex.wait(settings.settle_s)
    z0 = sim.object_pose()[2, 3]
    cap = camera.capture(rng=seed)
    planned: PickPlan = plan_pick(robot, cap.cloud, cap.T_base_camera, strategy, sim.arm_q(),
                                  pick_options)

    def result(success, status, reason, sim_time, wall):
        return TrialResult(sim.object_name, strategy, float(x), float(y), float(yaw), success,
                           status, reason, float(sim.object_pose()[2, 3] - z0),
                           fingers_touching(sim), ex.track_error, planned.time_s, sim_time, wall)

    if not planned.ok:
        return result(False, planned.status, planned.reason, 0.0, 0.0)
    t0, w0 = sim.data.time, time.perf_counter()
    ex.run(planned.trajectory)
    ex.wait(settings.hold_s)
    sim_time, wall = sim.data.time - t0, time.perf_counter() - w0
    lift, touching = sim.object_pose()[2, 3] - z0, fingers_touching(sim)
    ok = bool(lift >= settings.min_lift and touching == 2)
    reason = "" if ok else (f"object {lift:.3f} m above its start, "
                            f"{touching} finger(s) touching it")
    return result(ok, "lifted" if ok else "dropped", reason, sim_time, wall)
