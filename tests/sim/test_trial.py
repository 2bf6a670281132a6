import numpy as np
import pytest

pytest.importorskip("mujoco")

from optgrasp.errors import InvalidInput  # noqa: E402
from optgrasp.hardware.samples import ServoHealth, StopReport  # noqa: E402
from optgrasp.pipeline import FINGER_TRAVEL, PickState, pick  # noqa: E402
from optgrasp.robot import load_robot  # noqa: E402
from optgrasp.sim.camera import Kinect  # noqa: E402
from optgrasp.sim.driver import FingerFault, SimArm  # noqa: E402
from optgrasp.sim.plan import plan_pick, strategy_planner, tuned_options  # noqa: E402
from optgrasp.sim.scene import build_scene, place_object, reset  # noqa: E402
from optgrasp.sim.trial import Q_REST, TrialSettings, fingers_touching, run_trial  # noqa: E402

ROBOT = load_robot()
SIM = build_scene(ROBOT, "juice box")
CAM = Kinect(SIM)
POSE = (0.40, -0.22, 0.5)


def test_thesis_strategy_picks_an_upright_juice_box():
    r = run_trial(ROBOT, SIM, CAM, "thesis", *POSE, seed=1)
    assert r.status == "lifted" and r.success and r.reason == ""
    assert r.lift >= 0.05 and r.fingers_touching == 2
    assert r.sim_time_s > 1.0  # the 1 s hold is simulated


def test_the_criterion_is_applied_to_the_final_state():
    # same trial, but asking for a lift the trajectory (0.10 m) cannot give
    r = run_trial(ROBOT, SIM, CAM, "thesis", *POSE, seed=1, settings=TrialSettings(min_lift=0.3))
    assert not r.success and r.status == "dropped"
    assert 0.05 < r.lift < 0.3 and r.fingers_touching == 2
    assert "m above its start, 2 finger(s) touching it" in r.reason


def test_pick_executes_the_trajectory_on_the_simulated_arm():
    place_object(SIM, *POSE)
    reset(SIM, Q_REST)
    CAM.look(0.0, 0.85)
    arm = SimArm(SIM)
    cap = CAM.capture(rng=2)
    t0, z0 = SIM.data.time, SIM.object_pose()[2, 3]
    rep = pick(ROBOT, cap.cloud, T_base_camera=cap.T_base_camera, q_start=SIM.arm_q(),
               planner=strategy_planner("optimised"), driver=arm)
    assert rep.state is PickState.DONE, rep.reason
    assert [s.stage.value for s in rep.stages][-4:] == ["execute", "close_gripper", "lift",
                                                        "verify"]
    assert all(e.ok and e.deadline_misses == 0 for e in rep.executions)
    moving = [s for s in rep.trajectory.segments if not s.is_hold and s.duration > 0]
    assert len(rep.executions) == len(moving)
    # the physics ran the whole trajectory in simulated time, the gripper's close included
    assert SIM.data.time - t0 == pytest.approx(rep.trajectory.duration, abs=0.01)
    np.testing.assert_allclose(rep.stage("verify").result.q, rep.trajectory.segments[-1].q_to,
                               atol=0.01)
    assert arm.track_error < 0.2
    assert fingers_touching(SIM) == 2 and SIM.object_pose()[2, 3] - z0 > 0.05
    # the fingers read back after the close: stopped by the box, not at the closed angle
    closed = arm.servo_map.gripper.closed_rad
    assert rep.gripper.ok and len(rep.gripper.angle) == 2
    assert all(a - closed > FINGER_TRAVEL for a in rep.gripper.angle.values())


class FaultAtClose(SimArm):
    """A SimArm whose first finger servo produces ``fault`` from the close on."""

    def __init__(self, sim, fault: FingerFault) -> None:
        super().__init__(sim)
        self.fault = fault

    def close_gripper(self):
        self.inject(self.servo_map.gripper.servos[0].id, self.fault)
        return super().close_gripper()


def _pick(arm, seed: int = 2):
    place_object(SIM, *POSE)
    reset(SIM, Q_REST)
    CAM.look(0.0, 0.85)
    cap = CAM.capture(rng=seed)
    return pick(ROBOT, cap.cloud, T_base_camera=cap.T_base_camera, q_start=SIM.arm_q(),
                planner=strategy_planner("optimised"), driver=arm)


@pytest.mark.parametrize("fault", list(FingerFault), ids=lambda f: f.value)
def test_a_finger_fault_at_the_close_ends_the_pick_as_gripper_failed(fault):
    reset(SIM, Q_REST)
    arm = FaultAtClose(SIM, fault)
    rep = _pick(arm)
    assert rep.state is PickState.GRIPPER_FAILED, rep.reason
    assert rep.stages[-1].stage is PickState.CLOSE_GRIPPER and not rep.stages[-1].ok
    sid = arm.servo_map.gripper.servos[0].id
    why = {FingerFault.DEAD: f"gripper: ID {sid} (gripper) no_reply",
           FingerFault.IGNORE_GOALS: f"gripper: servo ID(s) [{sid}] answered but did not take "
                                     "the goal",
           FingerFault.STALL: f"gripper: the fingers did not close: ID {sid} at "}[fault]
    assert rep.reason.startswith(why)
    # the arm is held where it is and still answers; the fingers as last read back
    assert isinstance(rep.stop, StopReport) and rep.stop.action == "hold"
    assert rep.arm_state is not None and rep.gripper is not None
    health = {s.id: s.health for s in rep.gripper.servos}
    assert health[sid] is (ServoHealth.NO_REPLY if fault is FingerFault.DEAD else ServoHealth.OK)
    assert not any(s.stage is PickState.LIFT for s in rep.stages)


def test_a_dead_finger_before_the_approach_ends_the_pick_as_gripper_failed():
    reset(SIM, Q_REST)
    arm = SimArm(SIM)
    sid = arm.servo_map.gripper.servos[1].id
    arm.inject(sid, "dead")
    rep = _pick(arm)
    assert rep.state is PickState.GRIPPER_FAILED, rep.reason
    assert rep.stages[-1].stage is PickState.EXECUTE
    assert rep.reason == f"approach: gripper: ID {sid} (gripper) no_reply"


def test_tuned_options_grasp_nearer_the_centre():
    place_object(SIM, 0.435, -0.174, 0.36)
    reset(SIM, Q_REST)
    CAM.look(0.0, 0.85)
    cap = CAM.capture(rng=1)
    centre = SIM.object_pose()[:3, 3]
    off = []
    for options in (None, tuned_options()):
        p = plan_pick(ROBOT, cap.cloud, cap.T_base_camera, "optimised", Q_REST, options)
        assert p.ok, p.reason
        off.append(np.linalg.norm(p.plan.grasp_pose[:3, 3] - centre))
    assert off[1] < off[0]


def test_an_untouched_object_stays_on_the_table():
    place_object(SIM, *POSE)
    reset(SIM, Q_REST)
    arm = SimArm(SIM)
    z0 = SIM.object_pose()[2, 3]
    arm.wait(1.0)
    assert abs(SIM.object_pose()[2, 3] - z0) < 1e-3 and fingers_touching(SIM) == 0


def test_bad_inputs_name_the_value():
    with pytest.raises(InvalidInput, match="strategy must be one of .* got 'magic'"):
        run_trial(ROBOT, SIM, CAM, "magic", *POSE)
    with pytest.raises(InvalidInput, match="strategy must be one of .* got 'magic'"):
        plan_pick(ROBOT, None, np.eye(4), "magic", Q_REST)
    with pytest.raises(InvalidInput, match="pick_options apply to the optimised strategy only, "
                                           "not 'thesis'"):
        plan_pick(ROBOT, None, np.eye(4), "thesis", Q_REST, pick_options={"weights": None})
    other = Kinect(build_scene(ROBOT, "book"))
    with pytest.raises(InvalidInput, match="camera belongs to another scene"):
        run_trial(ROBOT, SIM, other, "thesis", *POSE)
    with pytest.raises(InvalidInput, match=r"TrialSettings.rate_hz must be > 0, got 0"):
        TrialSettings(rate_hz=0)
    with pytest.raises(InvalidInput,
                       match=r"TrialSettings.hold_s must be a finite number, got nan"):
        TrialSettings(hold_s=float("nan"))
    with pytest.raises(InvalidInput, match=r"TrialSettings.min_lift must be >= 0, got -1"):
        TrialSettings(min_lift=-1)


def test_a_verify_failure_is_kept_in_the_reason_of_a_lifted_object():
    # the arm ends a few mrad off its plan: a tolerance of 1e-6 rad fails pick's verify
    r = run_trial(ROBOT, SIM, CAM, "optimised", *POSE, seed=1,
                  pick_options={"verify_tolerance": 1e-6})
    assert r.success and r.status == "lifted"
    assert r.reason.startswith("verify failed: arm at ") and "rad from the planned" in r.reason


def test_an_arm_left_behind_its_trajectory_is_a_tracking_failure(monkeypatch):
    import optgrasp.pipeline as pipeline

    # a start tolerance below the lag at the end of every move: pick stops before the
    # second segment, as it stops an arm pushed off its trajectory
    monkeypatch.setattr(pipeline, "START_TOLERANCE", 1e-6)
    r = run_trial(ROBOT, SIM, CAM, "thesis", *POSE, seed=1)
    assert not r.success and r.status == "tracking_failed"
    assert " rad behind the trajectory on right_arm_j" in r.reason
    assert r.reason.endswith(f"(largest tracking error {r.track_error:.3f} rad)")
    assert r.sim_time_s > 1.0 and r.physics_time_s > 0.0
