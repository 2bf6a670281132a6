import numpy as np
import pytest

pytest.importorskip("mujoco")

from optgrasp.errors import InvalidInput  # noqa: E402
from optgrasp.robot import load_robot  # noqa: E402
from optgrasp.sim.camera import Kinect  # noqa: E402
from optgrasp.sim.plan import plan_pick, tuned_options  # noqa: E402
from optgrasp.sim.scene import build_scene, place_object, reset  # noqa: E402
from optgrasp.sim.trial import (Q_REST, TrialSettings, _Executor, fingers_touching,  # noqa: E402
                                run_trial)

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


def test_execution_tracks_the_trajectory_to_its_last_configuration():
    place_object(SIM, *POSE)
    reset(SIM, Q_REST)
    CAM.look(0.0, 0.85)
    cap = CAM.capture(rng=2)
    planned = plan_pick(ROBOT, cap.cloud, cap.T_base_camera, "optimised", SIM.arm_q())
    assert planned.ok, planned.reason
    ex = _Executor(SIM, 100.0)
    ex.run(planned.trajectory)
    ex.wait(0.5)
    np.testing.assert_allclose(SIM.arm_q(), planned.trajectory.segments[-1].q_to, atol=0.01)
    assert ex.track_error < 0.2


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
    ex = _Executor(SIM, 100.0)
    z0 = SIM.object_pose()[2, 3]
    ex.wait(1.0)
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
    with pytest.raises(InvalidInput, match=r"TrialSettings.hold_s must be a finite number, got nan"):
        TrialSettings(hold_s=float("nan"))
    with pytest.raises(InvalidInput, match=r"TrialSettings.min_lift must be >= 0, got -1"):
        TrialSettings(min_lift=-1)
