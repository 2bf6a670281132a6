"""clear_table: the table cleared object by object into a bin, each release at its width."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip("mujoco")

from optgrasp.clear import (  # noqa: E402
    JUSTINA_BIN,
    ClearOutcome,
    ClearState,
    clear_table,
    pick_order,
)
from optgrasp.errors import InvalidInput  # noqa: E402
from optgrasp.motion.settings import MotionSettings  # noqa: E402
from optgrasp.perception import perceive  # noqa: E402
from optgrasp.perception.synthetic import SceneObject, make_scene, place  # noqa: E402
from optgrasp.robot import load_robot  # noqa: E402
from optgrasp.sim.clutter import ClutterObject, build_clutter  # noqa: E402
from optgrasp.sim.driver import SimArm  # noqa: E402
from optgrasp.sim.scene import reset  # noqa: E402
from optgrasp.sim.tabletop import SyntheticTable  # noqa: E402
from optgrasp.sim.trial import Q_REST  # noqa: E402

ROBOT = load_robot()
HEAD = ROBOT.camera_pose(-0.3, 0.85)


class RecordingArm(SimArm):
    """The MuJoCo arm, recording every gripper width it is told to open to. The objects it
    picks are in a synthetic world, not between its fingers: it does not report the fingers'
    gap (they close on nothing), as the servo chain does not."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.opened: list[float | None] = []

    def open_gripper(self, width=None):
        self.opened.append(width)
        return dataclasses.replace(super().open_gripper(width), width=None)

    def close_gripper(self):
        return dataclasses.replace(super().close_gripper(), width=None)

    def read_gripper(self):
        return dataclasses.replace(super().read_gripper(), width=None)


def mujoco_arm(cls=None):
    """A MuJoCo arm, a ``RecordingArm`` or the subclass ``cls`` of it (its one object far out
    of reach, out of the synthetic cloud)."""
    clutter = build_clutter(ROBOT, [ClutterObject("milk drink", 1.05, 0.5)],
                            bin_region=JUSTINA_BIN)
    reset(clutter.sim, Q_REST)
    clutter.place_all()
    return (cls or RecordingArm)(clutter.sim)


def test_the_default_table_is_cleared_and_each_release_opens_to_its_width():
    from optgrasp.commands.clear import CLEAR_OBJECTS

    world = SyntheticTable([place(n, x, y, a) for n, x, y, a in CLEAR_OBJECTS], HEAD)
    arm = mujoco_arm()
    report = clear_table(ROBOT, world, arm, JUSTINA_BIN, on_picked=world.take)
    assert report.success and report.state is ClearState.EMPTY, report.reason
    assert report.placed == len(CLEAR_OBJECTS) and world.objects == []
    placed = [o for o in report.objects if o.outcome is ClearOutcome.PLACED]
    assert len(placed) == len(CLEAR_OBJECTS)
    # an object its touching neighbour blocks is tried again once the neighbour is gone
    for o in report.objects:
        if o.outcome is not ClearOutcome.PLACED:
            assert o.outcome is ClearOutcome.PICK_FAILED and "blocked by object" in o.reason
    releases = []
    for o in placed:
        assert o.place.success and o.place.region is JUSTINA_BIN
        (cmd,) = [s.gripper for s in o.carry.segments if s.gripper is not None]
        assert cmd.action == "open" and cmd.width == pytest.approx(o.place.release_width)
        releases.append(cmd.width)
    # each pick opens to the trajectory's width, each release to its planned width, in turn
    open_width = MotionSettings().open_width
    it = iter(arm.opened)
    for width in releases:
        assert any(w == pytest.approx(width) for w in it), (width, arm.opened)
    assert all(w == pytest.approx(open_width) or any(w == pytest.approx(r) for r in releases)
               for w in arm.opened)
    # nothing was released above another object in the bin
    boxes = [o.place.object_pose[:3, 3] for o in placed]
    for i in range(len(boxes)):
        for j in range(i):
            assert np.hypot(*(boxes[i][:2] - boxes[j][:2])) > 0.04


def test_an_object_nothing_can_take_ends_the_clearing_as_stuck():
    far = SyntheticTable([place("cereal box", 0.95, -0.30, 0.0)], HEAD)
    report = clear_table(ROBOT, far, mujoco_arm(), JUSTINA_BIN, on_picked=far.take)
    assert report.state is ClearState.STUCK and not report.success
    assert "could not be taken" in report.reason and report.remaining == 1
    assert [o.outcome for o in report.objects] == [ClearOutcome.PICK_FAILED]
    assert "pick unreachable" in report.objects[0].reason


def test_the_top_of_a_stack_comes_first():
    book = place("book", 0.42, -0.25, 0.1)
    on_top = SceneObject("juice box", "box", (0.095, 0.06, 0.135), 0.42, -0.25, 0.1,
                         z=0.75 + 0.03)
    milk = place("milk drink", 0.38, -0.42)
    syn = make_scene([milk, book, on_top], camera_pose=HEAD, rng=0)
    scene = perceive(syn.cloud)
    top = [i for i, o in enumerate(scene.objects) if o.supported_by is not None]
    assert len(top) == 1
    assert pick_order(scene)[0] == top[0]
    # an object that failed before goes last
    assert pick_order(scene, skip=[scene.objects[top[0]].box_centre])[-1] == top[0]


def test_bad_input():
    world = SyntheticTable([place("milk drink", 0.4, -0.3)], HEAD)
    with pytest.raises(InvalidInput, match="bin_region must be a PlaceRegion"):
        clear_table(ROBOT, world, object(), "bin")
    with pytest.raises(InvalidInput, match="needs a driver"):
        clear_table(ROBOT, world, None, JUSTINA_BIN)
    with pytest.raises(InvalidInput, match="max_rounds must be an integer >= 1"):
        clear_table(ROBOT, world, object(), JUSTINA_BIN, max_rounds=0)
    with pytest.raises(InvalidInput, match="must not set 'select'"):
        clear_table(ROBOT, world, object(), JUSTINA_BIN, pick_options={"select": 0})
    with pytest.raises(InvalidInput, match="cloud_source must return a PointCloud"):
        clear_table(ROBOT, lambda: "cloud", mujoco_arm(), JUSTINA_BIN)


def test_the_synthetic_table_loses_only_the_object_a_grasp_holds():
    world = SyntheticTable([place("milk drink", 0.4, -0.3), place("juice box", 0.4, -0.1)],
                           HEAD)
    world()
    T = np.eye(4)
    T[:3, 3] = (0.4, 0.3, 0.8)  # nothing there
    assert world.take(T) is None and len(world.objects) == 2
    T[:3, 3] = (0.4, -0.3, 0.79)
    assert world.take(T).name == "milk drink" and [o.name for o in world.objects] == ["juice box"]


def test_what_stands_beside_the_table_is_not_on_it():
    from types import SimpleNamespace

    from optgrasp.clear import on_table

    syn = make_scene([place("milk drink", 0.40, -0.30), place("juice box", 0.40, -0.10)],
                     camera_pose=HEAD, rng=0)
    scene = perceive(syn.cloud)
    assert on_table(scene, syn.cloud) == [0, 1]
    # an object in the bin at the table's side, its top above the table's height
    in_bin = SimpleNamespace(box_centre=np.array([0.10, -0.60, 0.80]))
    beside = SimpleNamespace(plane=scene.plane, objects=[scene.objects[0], in_bin,
                                                         scene.objects[1]])
    assert on_table(beside, syn.cloud) == [0, 2]
    assert pick_order(beside, among=on_table(beside, syn.cloud)) in ([0, 2], [2, 0])
    assert on_table(SimpleNamespace(plane=scene.plane, objects=[]), syn.cloud) == []


def test_an_object_still_standing_after_the_lift_is_missed_and_not_carried():
    # the world keeps the object where it was: the grasp held nothing
    world = SyntheticTable([place("milk drink", 0.40, -0.30)], HEAD)
    arm = mujoco_arm()
    q0 = arm.read_state().q
    report = clear_table(ROBOT, world, arm, JUSTINA_BIN)
    (rep,) = report.objects
    assert rep.outcome is ClearOutcome.MISSED and rep.place is None
    assert rep.reason.startswith("not held after the lift: the look where it stood: occupied")
    assert rep.reason.endswith("; the arm went home")
    assert rep.evidence[0].startswith("the look where it stood: occupied (")
    assert rep.carry.segments[-1].name == "home"  # straight home, nothing carried
    np.testing.assert_allclose(arm.read_state().q, q0, atol=0.05)
    assert report.placed == 0 and not report.success
    assert report.state is ClearState.STUCK and report.remaining == 1


class Script:
    """A cloud source that plays ``clouds`` in turn, then repeats the last."""

    def __init__(self, *clouds) -> None:
        self.clouds, self.calls = list(clouds), 0

    def __call__(self):
        self.calls += 1
        return self.clouds[min(self.calls, len(self.clouds)) - 1]


def _cloud(objects, rng=0):
    return make_scene(objects, camera_pose=HEAD, rng=rng).cloud


def test_an_object_found_again_where_it_stood_in_the_next_round_was_missed():
    # the look after the lift does not see it (hidden); the next round sees it 3.5 cm along
    # its long side from where it was picked: its box centre moved more than SAME_OBJECT
    box = place("juice box", 0.40, -0.30, 0.0)
    moved = place("juice box", 0.435, -0.30, 0.0)
    source = Script(_cloud([box]), _cloud([]), _cloud([moved], rng=2))
    report = clear_table(ROBOT, source, mujoco_arm(), JUSTINA_BIN)
    first = report.objects[0]
    assert first.outcome is ClearOutcome.MISSED and not first.held_until_release
    assert first.reason == ("the object is still on the table where it was picked: the grasp "
                            "did not hold it")
    assert first.evidence[0].startswith("the look where it stood: vacant")
    assert report.placed == 0 and report.state is ClearState.STUCK


def test_an_object_the_fingers_close_on_nothing_is_missed_and_the_clearing_goes_on():
    # the MuJoCo arm measures its fingers' gap: the object is only in the synthetic world,
    # so they close on nothing
    from optgrasp.pipeline import PickState

    world = SyntheticTable([place("milk drink", 0.40, -0.30)], HEAD)
    clutter = build_clutter(ROBOT, [ClutterObject("milk drink", 1.05, 0.5)],
                            bin_region=JUSTINA_BIN)
    reset(clutter.sim, Q_REST)
    clutter.place_all()
    arm = SimArm(clutter.sim)
    q0 = arm.read_state().q
    report = clear_table(ROBOT, world, arm, JUSTINA_BIN, on_picked=world.take)
    (rep,) = report.objects
    assert rep.pick.state is PickState.NOT_HELD and rep.outcome is ClearOutcome.MISSED
    assert rep.reason.startswith("pick not_held: gripper: at the close the fingers are 0 mm "
                                 "apart, the grasp closes across ")
    assert rep.reason.endswith(": they hold nothing; the arm went home")
    names = [seg.name for seg in rep.carry.segments]
    assert names[0] == "reopen" and names[1] == "back_grasp" and names[-1] == "home"
    np.testing.assert_allclose(arm.read_state().q, q0, atol=0.05)
    assert world.objects and report.state is ClearState.STUCK


class Slipping(SimArm):
    """A MuJoCo arm whose fingers read ``gap`` m apart after the close until ``reads`` more
    readings, then 0 (the object slipped out); no gap before the first close."""

    gap, reads = 0.06, 3

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.left = None

    def close_gripper(self):
        self.left = self.reads
        return dataclasses.replace(super().close_gripper(), width=self.gap)

    def read_gripper(self):
        state = super().read_gripper()
        if self.left is None:
            return dataclasses.replace(state, width=None)
        self.left -= 1
        return dataclasses.replace(state, width=self.gap if self.left >= 0 else 0.0)


def test_an_object_lost_on_the_way_to_the_bin_is_dropped_not_placed():
    world = SyntheticTable([place("milk drink", 0.40, -0.30)], HEAD)
    report = clear_table(ROBOT, world, mujoco_arm(Slipping), JUSTINA_BIN, on_picked=world.take)
    rep = report.objects[0]
    assert rep.outcome is ClearOutcome.DROPPED and not rep.placed
    assert rep.reason.startswith("dropped on the way: after segment ")
    assert "the fingers are 0 mm apart, the grasp closes across" in rep.reason
    assert any(e.startswith("after the lift the fingers are 60 mm apart") for e in rep.evidence)
    assert report.placed == 0


def test_an_object_held_until_the_release_is_placed_with_that_evidence():
    class Holding(Slipping):
        reads = 10**6

    world = SyntheticTable([place("milk drink", 0.40, -0.30)], HEAD)
    report = clear_table(ROBOT, world, mujoco_arm(Holding), JUSTINA_BIN, on_picked=world.take)
    (rep,) = report.objects
    assert rep.placed and rep.held_until_release and report.success
    assert rep.reason == "placed in bin: held until the release (the fingers 60 mm apart " \
                         "before it)"
    # the synthetic world draws no bin: the look into it cannot tell
    assert rep.evidence[-1].startswith("the look into bin around the spot: unknown")


class BlockedOnce(RecordingArm):
    """The fingers do not close on the first ``blocked`` closes (a fingertip on the object's
    top: they take the goal and stay), then work again once reopened."""

    blocked = 1

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.closes = 0

    def close_gripper(self):
        self.closes += 1
        if self.closes <= self.blocked:
            for f in self.servo_map.gripper.servos:
                self.inject(f.id, "stall")
        return super().close_gripper()

    def open_gripper(self, width=None):
        self.clear_faults()
        return super().open_gripper(width)


def test_fingers_blocked_at_the_close_fail_that_pick_only_and_the_clearing_goes_on():
    world = SyntheticTable([place("milk drink", 0.40, -0.30), place("juice box", 0.38, -0.10)],
                           HEAD)
    report = clear_table(ROBOT, world, mujoco_arm(BlockedOnce), JUSTINA_BIN,
                         on_picked=world.take)
    first = report.objects[0]
    assert first.outcome is ClearOutcome.PICK_FAILED
    assert first.reason.startswith("pick gripper_failed: gripper: the fingers did not close: ")
    assert first.reason.endswith("; the arm answers and the fingers opened again: they were "
                                 "blocked, the arm withdrew")
    assert first.carry.segments[0].name == "reopen" and first.carry.segments[-1].name == "home"
    assert report.success and report.placed == 2, [o.reason for o in report.objects]


def test_fingers_blocked_on_two_objects_in_a_row_end_the_clearing():
    class BlockedTwice(BlockedOnce):
        blocked = 2

    world = SyntheticTable([place("milk drink", 0.40, -0.30), place("juice box", 0.38, -0.10)],
                           HEAD)
    report = clear_table(ROBOT, world, mujoco_arm(BlockedTwice), JUSTINA_BIN,
                         on_picked=world.take)
    assert [o.outcome for o in report.objects] == [ClearOutcome.PICK_FAILED] * 2
    assert report.state is ClearState.ARM_FAILED
    assert report.reason == ("the fingers were blocked at the close on two objects in a row: "
                             "the gripper may be at fault")


def test_fingers_that_do_not_reopen_after_a_blocked_close_are_a_gripper_fault():
    class HalfWay(RecordingArm):
        """The fingers stall half closed, and stay stalled."""

        def close_gripper(self):
            super().close_gripper()
            self.wait(0.15)
            for f in self.servo_map.gripper.servos:
                self.inject(f.id, "stall")
            return self.read_gripper()

    world = SyntheticTable([place("milk drink", 0.40, -0.30)], HEAD)
    report = clear_table(ROBOT, world, mujoco_arm(HalfWay), JUSTINA_BIN,
                         on_picked=world.take)
    (rep,) = report.objects
    assert rep.outcome is ClearOutcome.EXECUTION_FAILED
    assert "; after the withdrawal ID " in rep.reason
    assert rep.reason.endswith(": the gripper is at fault")
    assert report.state is ClearState.ARM_FAILED


def test_an_object_the_bin_cannot_take_is_put_back_where_it_was_picked():
    from optgrasp.grasp.place import PlaceRegion

    far = PlaceRegion((1.6, -1.0, 0.4), (0.3, 0.3), kind="bin", wall_height=0.2,
                      drop_height=0.05, name="far bin")
    world = SyntheticTable([place("milk drink", 0.40, -0.30)], HEAD)
    arm = mujoco_arm()
    q0 = arm.read_state().q
    report = clear_table(ROBOT, world, arm, far, on_picked=world.take,
                         on_put_back=world.put_back)
    (rep,) = report.objects
    assert rep.outcome is ClearOutcome.NO_PLACE and rep.put_back
    assert "place unreachable" in rep.reason and "put back where it was picked" in rep.reason
    names = [s.name for s in rep.carry.segments]
    assert names[:4] == ["put_back", "put_down", "let_go", "back_grasp"] and names[-1] == "home"
    # the pick's way in, walked backwards
    way_in = [s.name for s in rep.pick.trajectory.segments if not s.is_hold]
    way_in = way_in[:way_in.index("grasp") + 1]
    assert names[3:-1] == [f"back_{n}" for n in reversed(way_in)]
    (cmd,) = [s.gripper for s in rep.carry.segments if s.gripper is not None]
    assert cmd.action == "open" and cmd.width > 0.065  # wider than the 65 mm drink
    # the world has it back, the clearing ends stuck rather than holding, the arm at home
    assert [o.name for o in world.objects] == ["milk drink"]
    assert report.state is ClearState.STUCK and report.remaining == 1
    np.testing.assert_allclose(arm.read_state().q, q0, atol=0.05)


def test_an_arm_fault_after_the_release_keeps_the_object_placed_and_ends_the_clearing():
    from optgrasp.errors import BusError

    class FailsAfterRelease(RecordingArm):
        """The bus fails on the first move after an open narrower than the approach's."""

        released = False

        def open_gripper(self, width=None):
            self.released |= width is not None and width < 0.099
            return super().open_gripper(width)

        def execute_samples(self, *args, **kwargs):
            if self.released:
                raise BusError("servo 3 does not answer")
            return super().execute_samples(*args, **kwargs)

    world = SyntheticTable([place("milk drink", 0.40, -0.30), place("juice box", 0.38, -0.10)],
                           HEAD)
    report = clear_table(ROBOT, world, mujoco_arm(FailsAfterRelease), JUSTINA_BIN,
                         on_picked=world.take)
    (rep,) = report.objects
    assert rep.placed and rep.fault == "withdraw: servo 3 does not answer"
    assert rep.reason == "placed in bin; then the arm failed: withdraw: servo 3 does not answer"
    assert report.state is ClearState.ARM_FAILED and report.reason == rep.fault
    assert report.placed == 1 and report.remaining == 1
