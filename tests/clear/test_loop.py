"""The outcome of a carry from the robot's evidence: the fingers read back on the way and a
look into the bin (small fakes for the pick, the place and the look)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import optgrasp.clear.loop as loop
from optgrasp.clear import JUSTINA_BIN, ClearOutcome
from optgrasp.clear.evidence import Look, Seen
from optgrasp.hardware.samples import GripperState
from optgrasp.robot import load_robot

ROBOT = load_robot()
MILK = SimpleNamespace(frame=np.eye(4), extents=np.array([0.065, 0.065, 0.09]))
PICK = SimpleNamespace(plan=SimpleNamespace(grasp_pose=np.eye(4), alternatives=()),
                       grasp_index=0, scene=SimpleNamespace(objects=[MILK]), object_index=0,
                       cloud="the pick's cloud")
PLACE = SimpleNamespace(object_pose=np.eye(4))


def _rounds():
    return loop._Rounds(ROBOT, lambda: "the look's cloud", None, JUSTINA_BIN, (), None,
                        100.0, None, None, {}, np.zeros(7))


def _gap(width):
    return GripperState({}, {}, {}, (), width)


@pytest.fixture
def bin_seen(monkeypatch):
    """What the look into the bin shows: set ``bin_seen.look``."""
    out = SimpleNamespace(look=Look(Seen.UNKNOWN, 0, 0, 400), calls=[])

    def bin_look(before, after, region, extents, spot=None):
        out.calls.append((before, after, region.name, spot is not None))
        return out.look

    monkeypatch.setattr(loop, "bin_look", bin_look)
    return out


def _outcome(readings):
    return _rounds().after_release(PICK, MILK, readings, PLACE)


def test_held_until_the_release_is_placed_and_the_look_is_taken_around_the_spot(bin_seen):
    outcome, why, seen, cloud = _outcome([("carry", _gap(0.063)), ("place", _gap(0.062))])
    assert outcome is ClearOutcome.PLACED and cloud == "the look's cloud"
    assert why == "placed in bin: held until the release (the fingers 62 mm apart before it)"
    assert seen[0] == "held until the release (the fingers 62 mm apart before it)"
    assert seen[1] == "the look into bin around the spot: unknown (0 of 400 cells occupied, 0 free)"
    assert bin_seen.calls == [("the pick's cloud", "the look's cloud", "bin", True)]


def test_held_until_the_release_is_placed_whatever_the_look_around_the_spot_shows(bin_seen):
    bin_seen.look = Look(Seen.VACANT, 0, 300, 400)
    outcome, why, seen, _ = _outcome([("place", _gap(0.062))])
    assert outcome is ClearOutcome.PLACED and why.startswith("placed in bin: held until")
    assert seen[1].startswith("the look into bin around the spot: vacant")


def test_lost_on_the_way_is_dropped(bin_seen):
    readings = [("raise", _gap(0.063)), ("carry_ready", _gap(0.0)), ("carry", _gap(0.0))]
    outcome, why, seen, _ = _outcome(readings)
    assert outcome is ClearOutcome.DROPPED
    assert why == ("dropped on the way: after segment 'carry_ready' the fingers are 0 mm apart, "
                   "the grasp closes across 65 mm")
    # far from the bin: a look that sees something arrive there does not make it placed
    bin_seen.look = Look(Seen.OCCUPIED, 40, 300, 400)
    assert _outcome(readings)[0] is ClearOutcome.DROPPED


def test_lost_above_the_spot_and_seen_arriving_is_placed(bin_seen):
    bin_seen.look = Look(Seen.OCCUPIED, 40, 300, 400)
    outcome, why, _, _ = _outcome([("raise", _gap(0.063)), ("carry", _gap(0.001))])
    assert outcome is ClearOutcome.PLACED
    assert why == ("placed in bin: lost above it (after segment 'carry' the fingers are 1 mm "
                   "apart, the grasp closes across 65 mm), and seen arriving")
    bin_seen.look = Look(Seen.UNKNOWN, 3, 30, 400)
    assert _outcome([("raise", _gap(0.063)), ("carry", _gap(0.001))])[0] is ClearOutcome.DROPPED


def test_without_a_measured_gap_the_look_into_the_bin_decides(bin_seen):
    assert _outcome([])[:2] == (ClearOutcome.PLACED, "placed in bin")
    bin_seen.look = Look(Seen.VACANT, 0, 300, 400)
    assert _outcome([("carry", _gap(None))])[:2] == (
        ClearOutcome.DROPPED, "not in bin: the look into it shows nothing new around the spot")


def test_the_carry_moves_slower_than_the_pick():
    from optgrasp.motion.settings import MotionSettings

    pick = MotionSettings()
    carry = loop.carry_settings(pick)
    assert carry.limits.velocity_scale == pytest.approx(0.5 * pick.limits.velocity_scale)
    assert carry.limits.acceleration == pytest.approx(pick.limits.acceleration / 3)
    assert carry.limits.jerk == pytest.approx(pick.limits.jerk / 3)
    assert carry.check_step == pick.check_step and carry.open_width == pick.open_width


def test_the_pick_keeps_clear_of_the_objects_already_in_the_bin(monkeypatch):
    """A pick's ways (a searched route may pass over the bin) see what was placed in the bin
    as known boxes, beside the fixtures given (the bin's walls)."""
    from optgrasp.collision.geometry import BoxObstacle
    from optgrasp.pipeline import PickState

    seen = {}

    def pick(robot, cloud, **options):
        seen.update(options)
        return SimpleNamespace(scene=None, success=False, state=PickState.UNREACHABLE,
                               reason="no feasible grasp")

    monkeypatch.setattr(loop, "pick", pick)
    wall = BoxObstacle(np.eye(4), np.array([0.3, 0.01, 0.1]))
    placed = BoxObstacle(np.eye(4), np.array([0.06, 0.06, 0.09]))
    rounds = loop._Rounds(ROBOT, lambda: None, None, JUSTINA_BIN, (), None, 100.0, None, None,
                          {"fixtures": (wall,)}, np.zeros(7))
    rep, _ = rounds.clear_one("a cloud", 0, [placed], 2)
    assert rep.outcome is ClearOutcome.PICK_FAILED
    assert seen["fixtures"] == (wall, placed) and seen["select"] == 0
    assert rounds.options["fixtures"] == (wall,)  # the next round adds its own
