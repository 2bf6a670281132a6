"""One grasp trial in physics: place, capture, pick, hold, judge.

The pick is :func:`optgrasp.pipeline.pick` (perceive -> plan -> trajectory ->
execute, close, lift, verify) with a :class:`~optgrasp.sim.driver.SimArm` as its
driver: the trajectory's samples (100 Hz by default) are the position actuators'
set points, held between samples as a servo bus would, the physics stepping at
the scene's timestep in simulated time; the gripper commands drive the finger
actuators. Success (the experiment's criterion): at the end of the hold the
object's bottom is at least ``min_lift`` m above the table top and both fingers
touch it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from optgrasp.errors import InvalidInput
from optgrasp.motion.settings import MotionSettings
from optgrasp.pipeline import PickState, pick
from optgrasp.sim.camera import DEFAULT_TILT, Kinect
from optgrasp.sim.driver import SimArm
from optgrasp.sim.plan import strategy_planner
from optgrasp.sim.scene import SimScene, place_object, reset

#: the arm's starting posture: hanging at rest (rad)
Q_REST = np.zeros(7)


@dataclass(frozen=True)
class TrialResult:
    """Outcome of one trial. ``status``: "lifted" (success), "dropped" (executed, object
    not held at the end), or the planning failure ("no_table", "no_object",
    "unreachable", "trajectory_invalid"), or "tracking_failed" (the arm fell too far behind
    its trajectory for pick to go on); ``reason`` says why, and also records a failed
    verify (final arm position off the plan) of a lifted object. ``lift`` (m) is the
    object's final rise above where it stood, ``fingers_touching`` how many fingers touch
    it, ``track_error`` the largest joint tracking error (rad, measured - commanded) over
    the streamed samples; times in s (planning, simulated, wall clock of the physics)."""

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
                raise InvalidInput(f"TrialSettings.{name} must be >= 0, "
                                   f"got {getattr(self, name)!r}")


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
    :func:`~optgrasp.pipeline.pick` (optimised strategy only), which runs the whole task
    on a :class:`~optgrasp.sim.driver.SimArm` of the scene.

    A pick that ends ``done`` or ``verify_failed`` (the arm further than pick's
    ``verify_tolerance`` from the plan's last configuration) is held for
    ``settings.hold_s`` and judged: "lifted" or "dropped"; a verify failure is kept in
    ``reason`` even when the object was lifted. Any other final state of the pick is the
    status, with pick's reason ("tracking_failed" when the arm fell more than
    :data:`~optgrasp.hardware.samples.START_TOLERANCE` behind the trajectory).

    ``plan_time_s`` is the wall-clock time of the pick outside the physics (planning,
    mostly), ``physics_time_s`` that of the physics steps (execution and hold)."""
    planner = strategy_planner(strategy, pick_options)
    if camera.sim is not sim:
        raise InvalidInput("camera belongs to another scene")
    options = dict(pick_options or {})
    motion = options.get("motion_settings") or MotionSettings()
    place_object(sim, x, y, yaw)
    reset(sim, Q_REST)
    camera.look(settings.pan, settings.tilt)
    arm = SimArm(sim, open_width=motion.open_width, close_width=motion.close_width)
    arm.wait(settings.settle_s)
    z0 = sim.object_pose()[2, 3]
    cap = camera.capture(rng=seed)
    t0, w0, p0 = sim.data.time, time.perf_counter(), arm.physics_wall_s
    rep = pick(robot, cap.cloud, T_base_camera=cap.T_base_camera, q_start=sim.arm_q(),
               planner=planner, driver=arm, rate_hz=settings.rate_hz, **options)
    physics = arm.physics_wall_s - p0
    plan_time = time.perf_counter() - w0 - physics

    def result(success: bool, status: str, reason: str) -> TrialResult:
        return TrialResult(sim.object_name, strategy, float(x), float(y), float(yaw), success,
                           status, reason, float(sim.object_pose()[2, 3] - z0),
                           fingers_touching(sim), arm.track_error, plan_time,
                           float(sim.data.time - t0), arm.physics_wall_s - p0)

    if rep.state is PickState.TRACKING_FAILED:
        return result(False, rep.state.value, f"{rep.reason} (largest tracking error "
                                              f"{arm.track_error:.3f} rad)")
    if rep.state not in (PickState.DONE, PickState.VERIFY_FAILED):
        return result(False, rep.state.value, rep.reason)
    arm.wait(settings.hold_s)
    lift, touching = sim.object_pose()[2, 3] - z0, fingers_touching(sim)
    ok = bool(lift >= settings.min_lift and touching == 2)
    why = [] if rep.state is PickState.DONE else [f"verify failed: {rep.reason}"]
    if not ok:
        why.append(f"object {lift:.3f} m above its start, {touching} finger(s) touching it")
    return result(ok, "lifted" if ok else "dropped", "; ".join(why))
