import threading

import coal
import numpy as np
import pytest

from optgrasp.errors import InvalidInput
from optgrasp.grasp.gripper import JUSTINA_GRIPPER
from optgrasp.grasp.neighbours import hand_boxes
from optgrasp.hardware.arm import ArmDriver
from optgrasp.hardware.bus import DynamixelBus
from optgrasp.hardware.driver import Command, RecordingDriver
from optgrasp.hardware.samples import StopAction
from optgrasp.hardware.servo_map import load_servo_map
from optgrasp.hardware.servos import rad_to_ticks
from optgrasp.hardware.sim import Fault, SimulatedChain, goals_outside_limits
from optgrasp.motion.settings import MotionSettings
from optgrasp.perception import PointCloud
from optgrasp.perception.synthetic import SceneObject, make_scene, place
from optgrasp.perception.table import table_box
from optgrasp.pipeline import PickState, pick, select_object


@pytest.fixture(scope="module")
def table_scene(robot):
    objs = [place("juice box", 0.40, -0.25, 0.3), place("milk drink", 0.36, -0.45, 0.0)]
    return make_scene(objs, camera_pose=robot.camera_pose(-0.3, 0.85), rng=1)


@pytest.fixture()
def sim_arm(robot):
    smap = load_servo_map()
    # a generous reply deadline: the chain's thread shares a loaded machine with the test
    with SimulatedChain(smap) as chain, DynamixelBus(chain.port, latency_s=0.03) as bus:
        arm = ArmDriver(bus, smap, robot.lower, robot.upper, robot.joint_names,
                        velocity_limit=robot.velocity_limit)
        arm.connect()
        yield chain, arm


def _goals_within_limits(chain, smap, robot):
    assert goals_outside_limits(chain.goal_log, smap, robot.lower, robot.upper) == []
    assert chain.goal_log  # something was written


def test_dry_run_plans_without_a_driver(robot, table_scene):
    rep = pick(robot, table_scene.cloud)
    assert rep.state is PickState.PLANNED, rep.reason
    assert [s.stage for s in rep.stages] == [PickState.PERCEIVE, PickState.SELECT_OBJECT,
                                             PickState.PLAN_GRASP, PickState.PLAN_MOTION]
    assert rep.plan.success and rep.trajectory.success
    np.testing.assert_allclose(robot.fk(rep.plan.q), rep.plan.grasp_pose, atol=1e-6)
    assert len(rep.scene.objects) == 2
    assert not rep.success


def test_pick_runs_end_to_end_on_the_simulated_chain(robot, table_scene, sim_arm):
    chain, arm = sim_arm
    rep = pick(robot, table_scene.cloud, driver=arm)
    assert rep.state is PickState.DONE, rep.reason
    assert rep.success
    assert [s.stage.value for s in rep.stages] == [
        "perceive", "select_object", "plan_grasp", "plan_motion", "execute", "close_gripper",
        "lift", "verify"]
    assert all(s.ok and s.time_s >= 0 for s in rep.stages)
    assert all(e.ok for e in rep.executions)
    final = arm.read_state().q
    np.testing.assert_allclose(final, rep.trajectory.segments[-1].q_to, atol=0.05)
    _goals_within_limits(chain, load_servo_map(), robot)


def test_bus_fault_during_execution_stops_the_arm(robot, table_scene, sim_arm):
    chain, arm = sim_arm
    smap = load_servo_map()
    timer = threading.Timer(0.8, chain.inject, args=(smap.joints[3].id, Fault.DROP, 10_000))
    timer.start()
    try:
        rep = pick(robot, table_scene.cloud, driver=arm)
    finally:
        timer.cancel()
    chain.clear_faults()
    assert rep.state is PickState.BUS_ERROR
    assert "bus_error" in rep.reason
    assert rep.stages[-1].stage is PickState.EXECUTE and not rep.stages[-1].ok
    assert rep.executions and rep.executions[-1].stop_action in ("hold", "torque_off", "failed")
    _goals_within_limits(chain, smap, robot)


def test_no_table_is_a_named_failure(robot):
    pts = np.full((48, 64, 3), np.nan, np.float32)
    rep = pick(robot, PointCloud(pts, frame="base"))
    assert rep.state is PickState.NO_TABLE
    assert rep.reason
    assert rep.stages[-1].stage is PickState.PERCEIVE


def test_bare_table_has_no_object(robot):
    sc = make_scene([], camera_pose=robot.camera_pose(0.0, 0.85), rng=2)
    rep = pick(robot, sc.cloud)
    assert rep.state is PickState.NO_OBJECT
    assert rep.reason == "the table holds no object"


def test_object_out_of_reach_is_unreachable(robot):
    sc = make_scene([place("juice box", 1.05, 0.30, 0.0)], camera_pose=robot.camera_pose(0.0, 0.6),
                    rng=3)
    rep = pick(robot, sc.cloud)
    assert rep.state is PickState.UNREACHABLE, rep.reason
    assert rep.reason.startswith("no feasible grasp")
    assert rep.plan is not None and not rep.plan.success


def test_selection(robot, table_scene):
    from optgrasp.perception import perceive

    scene = perceive(table_scene.cloud)
    shoulder = robot.dh_base_pose[:3, 3]
    k = select_object(scene, "nearest", shoulder)
    d = [np.hypot(*(o.box_centre[:2] - shoulder[:2])) for o in scene.objects]
    assert k == int(np.argmin(d))
    assert select_object(scene, 1) == 1
    with pytest.raises(InvalidInput, match="object selection must be an index or one of"):
        select_object(scene, "heaviest")
    rep = pick(robot, table_scene.cloud, select=7)
    assert rep.state is PickState.NO_OBJECT
    assert "object index 7 out of range: the scene has 2 objects" in rep.reason


def test_table_box_spans_the_table_inliers(robot, table_scene):
    from optgrasp.perception import perceive

    scene = perceive(table_scene.cloud)
    T, ext = table_box(scene.plane, table_scene.cloud)
    assert T[:3, 2] @ [0, 0, 1] > 0.99
    assert T[2, 3] + ext[2] / 2 == pytest.approx(0.75, abs=0.01)  # top face on the table
    inl = table_scene.cloud.flat[scene.plane.inliers.reshape(-1)]
    local = (inl - T[:3, 3]) @ T[:3, :3]
    inside = np.all(np.abs(local[:, :2]) <= ext[:2] / 2 + 1e-6, axis=1)
    assert inside.mean() > 0.98


def test_bad_input_raises_before_anything_moves(robot, table_scene):
    with pytest.raises(InvalidInput, match="cloud must be a PointCloud, got ndarray"):
        pick(robot, np.zeros((10, 3)))
    cam = table_scene.cloud.transform(np.linalg.inv(robot.camera_pose(-0.3, 0.85)), frame="camera")
    with pytest.raises(InvalidInput, match="is in the 'camera' frame: pass T_base_camera"):
        pick(robot, cam)
    with pytest.raises(InvalidInput, match="rate_hz must be a finite positive number, got 0"):
        pick(robot, table_scene.cloud, rate_hz=0)
    with pytest.raises(InvalidInput, match=r"q_start must have shape \(7,\)"):
        pick(robot, table_scene.cloud, q_start=np.zeros(3))


def test_a_baseline_planner_runs_through_the_same_pipeline(robot, table_scene):
    from optgrasp.grasp.baselines import plan_position_only, plan_thesis

    for planner, strategy in ((plan_thesis, "thesis"), (plan_position_only, "position_only")):
        rep = pick(robot, table_scene.cloud, planner=planner)
        assert rep.stages[2].stage is PickState.PLAN_GRASP
        assert rep.plan is not None and rep.plan.strategy == strategy
        assert rep.state in (PickState.PLANNED, PickState.UNREACHABLE,
                             PickState.TRAJECTORY_INVALID), rep.reason


def test_a_blocked_approach_is_rerouted_around_the_table(robot):
    # the straight move from the ready posture to this box's pre-grasp, and the one
    # through the raised pre-grasp, both sweep the hand through the table or the box
    scene = make_scene([place("juice box", 0.423, -0.208, -1.05)],
                       camera_pose=robot.camera_pose(0.0, 0.85), rng=1)
    rep = pick(robot, scene.cloud)
    assert rep.state is PickState.PLANNED, rep.reason
    names = [s.name for s in rep.trajectory.segments]
    assert names[0] == "ready" and names[1] == "route1"
    assert names[names.index("approach"):] == ["approach", "grasp", "close", "lift", "retreat"]
    assert rep.trajectory.success
    assert min(s.clearance.table for s in rep.trajectory.segments) >= 0.003


def test_the_object_stays_at_the_lift_pose_when_carrying_it_back_collides(robot):
    scene = make_scene([place("juice box", 0.424, -0.146, -0.82)],
                       camera_pose=robot.camera_pose(0.0, 0.85), rng=1)
    rep = pick(robot, scene.cloud)
    assert rep.state is PickState.PLANNED, rep.reason
    last = rep.trajectory.segments[-1]
    assert last.name == "retreat" and last.duration == 0.0
    grasp = rep.plan if rep.grasp_index == 0 else rep.plan.alternatives[rep.grasp_index - 1]
    np.testing.assert_array_equal(last.q_to, grasp.q_lift)


def test_the_gripper_is_opened_before_the_approach(robot, table_scene, sim_arm):
    chain, arm = sim_arm
    smap = load_servo_map()
    rep = pick(robot, table_scene.cloud, driver=arm)
    assert rep.state is PickState.DONE, rep.reason
    g = smap.gripper
    fingers = {f.id: int(rad_to_ticks(g.open_rad, f.direction, f.zero_ticks)) for f in g.servos}
    log = chain.goal_log
    first_open = next(i for i, r in enumerate(log)
                      if r.servo_id in fingers and r.ticks == fingers[r.servo_id])
    assert {r.servo_id for r in log[first_open:first_open + len(fingers)]} == set(fingers)
    # joint goals before it: the hold goal of connect(), then the segments before the approach
    moving = [s.name for s in rep.trajectory.segments if not s.is_hold and s.duration > 0]
    before = sum(e.n_sent for n, e in zip(moving, rep.executions, strict=True)
                 if n in moving[:moving.index("approach")])
    j1 = smap.joints[0].id
    assert sum(r.servo_id == j1 for r in log[:first_open]) == 1 + before


def _recording(robot, cls=RecordingDriver):
    """A recording driver of ``cls`` starting at the zero posture."""
    return cls(robot.lower, robot.upper, np.zeros(robot.nq))


def _calls(drv) -> list[tuple]:
    """The driver's commands as (kind,) or (kind, value) tuples."""
    out = []
    for c in drv.commands:
        if c.kind == "execute":
            out.append(("execute", len(c.data[0])))
        elif c.kind in ("wait", "stop"):
            out.append((c.kind, c.data))
        else:
            out.append((c.kind,))
    return out


def test_pick_opens_before_the_approach_and_waits_through_the_driver(robot, table_scene):
    drv = _recording(robot)
    rep = pick(robot, table_scene.cloud, driver=drv)
    assert rep.state is PickState.DONE, rep.reason
    moving = [s.name for s in rep.trajectory.segments if not s.is_hold and s.duration > 0]
    calls = _calls(drv)
    kinds = [c[0] for c in calls]
    assert kinds.count("open_gripper") == 1 and kinds.count("close_gripper") == 1
    # open right before the approach is streamed; the close is followed by the driver's
    # wait of the trajectory's gripper time (not a sleep of the caller's)
    assert kinds.index("open_gripper") == moving.index("approach")
    k = kinds.index("close_gripper")
    assert calls[k + 1] == ("wait", rep.trajectory.settings.gripper_time)
    assert kinds[k + 2:] == ["execute"] * (len(moving) - moving.index("grasp") - 1)
    assert "stop" not in kinds


def test_a_gripper_bus_error_before_the_approach_stops_the_arm(robot, table_scene):
    from optgrasp.errors import BusError

    class Failing(RecordingDriver):
        def open_gripper(self, width=None):
            raise BusError("no reply from the gripper servos")

    drv = _recording(robot, Failing)
    rep = pick(robot, table_scene.cloud, driver=drv)
    assert rep.state is PickState.BUS_ERROR
    assert rep.reason == "approach: gripper: no reply from the gripper servos"
    assert _calls(drv)[-1] == ("stop", StopAction.HOLD)
    assert len(rep.executions) == drv.kinds().count("execute")


def test_an_arm_held_back_ends_the_pick_as_a_tracking_failure(robot, table_scene):
    class Blocked(RecordingDriver):
        """Stops 0.3 rad short on joint 4 in the approach, as if the hand hit something."""

        def execute_samples(self, t, q, qd=None, *, rate_hz=100.0):
            rep = super().execute_samples(t, q, qd, rate_hz=rate_hz)
            if self.kinds().count("execute") == 2:
                self.q[3] -= 0.3
            return rep

    drv = _recording(robot, Blocked)
    rep = pick(robot, table_scene.cloud, driver=drv)
    assert rep.state is PickState.TRACKING_FAILED
    assert rep.reason.startswith(f"{rep.trajectory.segments[2].name}: the arm is 0.300 rad "
                                 "behind the trajectory on right_arm_j4 (tolerance 0.1 rad)")
    assert _calls(drv)[-1] == ("stop", StopAction.HOLD)
    assert drv.kinds().count("execute") == 2


def test_a_dead_bus_ends_every_pick_in_a_report(robot, table_scene):
    from optgrasp.errors import BusError

    class DeadAtClose(RecordingDriver):
        def close_gripper(self):
            raise BusError("serial port closed")

        def stop(self, *, torque_off=True):
            raise BusError("serial port closed")

    rep = pick(robot, table_scene.cloud, driver=_recording(robot, DeadAtClose))
    assert rep.state is PickState.BUS_ERROR
    assert rep.reason.startswith("gripper: serial port closed")
    assert str(rep.stop).startswith("stop failed")

    class DeadFromTheStart(RecordingDriver):
        def read_state(self):
            raise BusError("no status packet from servo ID 1")

    rep = pick(robot, table_scene.cloud, driver=_recording(robot, DeadFromTheStart))
    assert rep.state is PickState.BUS_ERROR and rep.stages == ()
    assert rep.reason == "reading the arm's start position: no status packet from servo ID 1"

    class Raising(RecordingDriver):
        def execute_samples(self, t, q, qd=None, *, rate_hz=100.0):
            raise BusError("writing to serial port '/dev/ttyUSB0' failed")

    rep = pick(robot, table_scene.cloud, driver=_recording(robot, Raising))
    assert rep.state is PickState.BUS_ERROR and "writing to serial port" in rep.reason
    assert rep.arm_state is not None  # the state reads still answer


def test_the_done_report_carries_the_measured_arm_and_the_gripper(robot, table_scene, sim_arm):
    _, arm = sim_arm
    rep = pick(robot, table_scene.cloud, driver=arm,
               motion_settings=MotionSettings(gripper_time=0.3))
    assert rep.state is PickState.DONE, rep.reason
    assert rep.arm_state is not None and rep.gripper is not None and rep.gripper.ok
    assert rep.stop is None
    assert all(len(e.servos) == 8 for e in rep.executions)


def test_fingers_stopped_by_the_object_close_and_fingers_that_never_moved_do_not(robot,
                                                                                 table_scene):
    from optgrasp.hardware.samples import StopReport

    g = load_servo_map().gripper

    class OnTheObject(RecordingDriver):
        """The fingers stop a quarter of the way, at the object's faces."""

        def wait(self, seconds):
            super().wait(seconds)
            if all(a == g.closed_rad for a in self.finger.values()):
                self.finger = {sid: g.open_rad + 0.25 * (g.closed_rad - g.open_rad)
                               for sid in self.finger}

    class Stuck(RecordingDriver):
        """The fingers take the goal but stay open."""

        def wait(self, seconds):
            self.commands.append(Command("wait", seconds))

    rep = pick(robot, table_scene.cloud, driver=_recording(robot, OnTheObject))
    assert rep.state is PickState.DONE, rep.reason
    assert list(rep.gripper.angle.values()) == pytest.approx([0.4, 0.4])
    drv = _recording(robot, Stuck)
    rep = pick(robot, table_scene.cloud, driver=drv)
    assert rep.state is PickState.GRIPPER_FAILED
    assert rep.reason == ("gripper: the fingers did not close: ID 9 at 0.600 rad, not closing "
                          "toward -0.200 rad, ID 10 at 0.600 rad, not closing toward -0.200 rad")
    assert _calls(drv)[-1] == ("stop", StopAction.HOLD) and isinstance(rep.stop, StopReport)
    assert rep.stages[-1].stage is PickState.CLOSE_GRIPPER


def test_pick_settings_are_one_config_that_keyword_options_replace(robot, table_scene):
    from optgrasp.pipeline import PickConfig

    cfg = PickConfig(select="largest", retreat=0.05)
    assert PickConfig.of(cfg, {"retreat": 0.0}) == PickConfig(select="largest", retreat=0.0)
    assert PickConfig.of(None, {}) == PickConfig()
    with pytest.raises(InvalidInput, match=r"unknown pick option\(s\) \['speed'\]"):
        pick(robot, table_scene.cloud, speed=2.0)
    with pytest.raises(InvalidInput, match="retreat must be a finite number >= 0, got -0.1"):
        PickConfig(retreat=-0.1)
    with pytest.raises(InvalidInput, match="verify_tolerance must be a finite number > 0"):
        PickConfig(verify_tolerance=0.0)
    with pytest.raises(InvalidInput, match="config must be a PickConfig, got dict"):
        pick(robot, table_scene.cloud, config={"select": 1})
    rep = pick(robot, table_scene.cloud, config=PickConfig(select=1))
    assert rep.object_index == 1 and rep.settings["select"] == 1


def test_the_other_object_is_an_obstacle_of_the_grasp_and_the_motion(robot, table_scene):
    rep = pick(robot, table_scene.cloud)
    assert rep.state is PickState.PLANNED, rep.reason
    neighbour = rep.plan.settings["obstacles"][0]
    assert neighbour.startswith("object 1 (")
    margin = MotionSettings().obstacle_margin
    for seg in rep.trajectory.segments:
        assert seg.clearance.obstacle_name in rep.plan.settings["obstacles"]
        assert seg.clearance.obstacle >= margin


def test_a_neighbour_at_the_default_grasp_s_finger_makes_pick_choose_another(robot):
    T_cam = robot.camera_pose(-0.3, 0.85)
    juice = place("juice box", 0.40, -0.25, 0.3)
    alone = pick(robot, make_scene([juice], camera_pose=T_cam, rng=1).cloud)
    G = alone.plan.grasp_pose
    frames, extents = hand_boxes(JUSTINA_GRIPPER)
    finger = (G @ frames[1])[:3, 3]
    p = finger + 0.02 * np.sign((finger - G[:3, 3]) @ G[:3, 1]) * G[:3, 1]
    yaw = float(np.arctan2(G[1, 1], G[0, 1]))
    box = SceneObject("neighbour", "box", (0.04, 0.05, 0.10), float(p[0]), float(p[1]), yaw)
    sc = make_scene([juice, box], camera_pose=T_cam, rng=1)
    rep = pick(robot, sc.cloud, select=0)
    assert rep.state is PickState.PLANNED, rep.reason
    assert rep.plan.label != alone.plan.label
    assert any(n.startswith("object 1 (") for n in rep.plan.settings["obstacles"])
    # the open hand on its way in keeps the margin from the true neighbour box (coal)
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    B = sc.poses[1]
    T_box = coal.Transform3s(B[:3, :3], B[:3, 3])
    plan, worst = rep.plan, np.inf
    for s in np.linspace(0.0, 1.0, 30):
        T = robot.fk(plan.q_pregrasp + s * (plan.q - plan.q_pregrasp))
        for F, e in zip(frames, extents, strict=True):
            H = T @ F
            res.clear()
            worst = min(worst, coal.distance(coal.Box(*e), coal.Transform3s(H[:3, :3], H[:3, 3]),
                                             coal.Box(*box.size), T_box, req, res))
    assert worst >= 0.01


def test_a_blind_pick_sees_only_the_table_and_the_target(robot, table_scene):
    rep = pick(robot, table_scene.cloud, avoid_obstacles=False)
    assert rep.state is PickState.PLANNED, rep.reason
    assert all(seg.clearance.obstacle is None for seg in rep.trajectory.segments)
    assert not rep.plan.settings.get("obstacles")
    with pytest.raises(InvalidInput, match="avoid_obstacles must be True or False, got 1"):
        pick(robot, table_scene.cloud, avoid_obstacles=1)


def test_the_trajectory_s_gripper_width_reaches_the_driver(robot, table_scene):
    from optgrasp.hardware.servo_map import gripper_angle

    drv = _recording(robot)
    settings = MotionSettings(open_width=0.08)
    rep = pick(robot, table_scene.cloud, driver=drv, motion_settings=settings)
    assert rep.state is PickState.DONE, rep.reason
    opens = [c.data for c in drv.commands if c.kind == "open_gripper"]
    assert opens == [pytest.approx(gripper_angle(drv.servo_map.gripper, 0.08))]


def test_a_fixture_is_kept_clear_by_the_grasp_and_the_motion(robot, table_scene):
    # a board standing on the table between the two objects, which the camera does not see
    board = np.eye(4)
    board[:3, 3] = (0.38, -0.35, 0.75 + 0.075)
    rep = pick(robot, table_scene.cloud, select=0, fixtures=((board, (0.20, 0.01, 0.15)),))
    assert rep.state is PickState.PLANNED, rep.reason
    assert "fixture 1" in rep.plan.settings["obstacles"]
    # the side grasp chosen without the board would put the arm through it
    assert rep.plan.label != pick(robot, table_scene.cloud, select=0).plan.label
    margin = MotionSettings().obstacle_margin
    for seg in rep.trajectory.segments:
        assert seg.clearance.obstacle >= margin
    # seen by the blind pick too: fixtures are known, not perceived
    blind = pick(robot, table_scene.cloud, select=0, avoid_obstacles=False,
                 fixtures=((board, (0.20, 0.01, 0.15)),))
    assert blind.state is PickState.PLANNED, blind.reason
    assert list(blind.plan.settings["obstacles"]) == ["fixture 1"]
    with pytest.raises(InvalidInput, match="fixtures must be a tuple of boxes, got dict"):
        pick(robot, table_scene.cloud, fixtures={})
    with pytest.raises(InvalidInput, match=r"fixtures\[0\] extents must be three sizes > 0"):
        pick(robot, table_scene.cloud, fixtures=((board, (0.2, 0.0, 0.1)),))


class _Measuring(RecordingDriver):
    """A recording driver whose fingers report a measured gap: ``gaps[0]`` after the close,
    ``gaps[1]`` once the arm moved on after it (the lift)."""

    gaps = (0.06, 0.06)

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.closed = self.lifted = False

    def close_gripper(self):
        self.closed = True
        return super().close_gripper()

    def execute_samples(self, *args, **kwargs):
        self.lifted = self.closed
        return super().execute_samples(*args, **kwargs)

    def read_gripper(self):
        from dataclasses import replace

        gap = 0.10 if not self.closed else self.gaps[1 if self.lifted else 0]
        return replace(super().read_gripper(), width=gap)


def test_a_measured_gap_as_wide_as_the_grasp_holds_the_object(robot, table_scene):
    from optgrasp.pipeline import planned_grip_width

    rep = pick(robot, table_scene.cloud, driver=_recording(robot, _Measuring))
    assert rep.state is PickState.DONE, rep.reason
    assert rep.gripper.width == pytest.approx(0.06)
    assert 0.05 < planned_grip_width(rep) < 0.10  # the juice box or the milk drink across


def test_fingers_that_close_on_nothing_do_not_hold_it_and_the_lift_does_not_run(
        robot, table_scene):
    class Empty(_Measuring):
        gaps = (0.001, 0.001)

    drv = _recording(robot, Empty)
    rep = pick(robot, table_scene.cloud, driver=drv)
    assert rep.state is PickState.NOT_HELD and not rep.success
    assert rep.stages[-1].stage is PickState.CLOSE_GRIPPER
    assert rep.reason.startswith("gripper: at the close the fingers are 1 mm apart, the grasp "
                                 "closes across ")
    assert rep.reason.endswith(" mm of the object: they hold nothing")
    assert _calls(drv)[-1] == ("stop", StopAction.HOLD)
    assert rep.arm_state is not None  # the arm still answers: where it is, is kept


def test_an_object_that_slips_out_during_the_lift_is_not_held(robot, table_scene):
    class Slips(_Measuring):
        gaps = (0.06, 0.0)

    rep = pick(robot, table_scene.cloud, driver=_recording(robot, Slips))
    assert rep.state is PickState.NOT_HELD
    assert rep.stages[-1].stage is PickState.VERIFY
    assert rep.reason.startswith("gripper: after the lift the fingers are 0 mm apart")


def test_a_gap_well_under_the_planned_width_holds_nothing_either(robot, table_scene):
    from optgrasp.pipeline import HOLD_FRACTION, planned_grip_width

    done = pick(robot, table_scene.cloud, driver=_recording(robot, _Measuring))
    narrow = 0.9 * HOLD_FRACTION * planned_grip_width(done)

    class Narrow(_Measuring):
        gaps = (narrow, narrow)

    rep = pick(robot, table_scene.cloud, driver=_recording(robot, Narrow))
    assert rep.state is PickState.NOT_HELD and "at the close" in rep.reason


def test_a_finger_pushed_past_the_closed_angle_counts_as_closed(robot, table_scene):
    g = load_servo_map().gripper

    class PastClosed(RecordingDriver):
        """One finger ends 0.08 rad past the closed angle, where it already was."""

        def close_gripper(self):
            sid = g.servos[1].id
            self.finger[sid] = self.finger_goal[sid] = g.closed_rad - 0.08
            return super().close_gripper()

        def wait(self, seconds):
            super().wait(seconds)
            if self.finger_goal[g.servos[1].id] == g.closed_rad:
                self.finger[g.servos[1].id] = g.closed_rad - 0.08

    rep = pick(robot, table_scene.cloud, driver=_recording(robot, PastClosed))
    assert rep.state is PickState.DONE, rep.reason
    assert rep.gripper.angle[g.servos[1].id] == pytest.approx(g.closed_rad - 0.08)
