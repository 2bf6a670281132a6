"""carry_motion: the ways there and home tried in order, the searched way home only when needed."""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import pytest

import optgrasp.clear.motions as motions
from optgrasp.clear import JUSTINA_BIN
from optgrasp.grasp.place import HeldObject
from optgrasp.profile import profile_of
from optgrasp.robot import load_robot

ROBOT = load_robot()


@dataclass(frozen=True)
class FakeTrajectory:
    success: bool
    status: str
    message: str
    names: tuple[str, ...]


def _place():
    q_ready = np.asarray(profile_of(ROBOT).ready, float)
    q = q_ready + 0.05
    return SimpleNamespace(q=q, q_preplace=q + 0.02, q_retreat=q + 0.01,
                           retreat_pose=ROBOT.fk(q + 0.01), preplace_pose=ROBOT.fk(q + 0.02),
                           release_width=0.08, region=JUSTINA_BIN)


@pytest.fixture
def tried(monkeypatch):
    """Every sequence of waypoint names carry_motion plans, and every route searched; the
    plans that pass are those whose names include one of ``tried.passing``."""
    out = SimpleNamespace(plans=[], searches=[], passing=set())

    def plan_motion(robot, q_start, steps, **_):
        names = tuple(w.name for w in steps)
        out.plans.append(names)
        ok = bool(out.passing & set(names))
        return FakeTrajectory(ok, "ok" if ok else "table_collision",
                              "" if ok else f"blocked: {names[0]}", names)

    def find_route(robot, q_from, q_to, **_):
        out.searches.append(np.asarray(q_to, float))
        return SimpleNamespace(success=True, vias=[0.5 * (np.asarray(q_from) + q_to)],
                               message="")

    monkeypatch.setattr(motions, "plan_motion", plan_motion)
    monkeypatch.setattr(motions, "find_route", find_route)
    monkeypatch.setattr(motions, "walls_hit", lambda *a, **k: "")
    return out


def _carry(q_ready):
    q_start = np.asarray(profile_of(ROBOT).ready, float) - 0.05
    held = HeldObject(np.array([0.06, 0.06, 0.09]), np.eye(4), name="milk")
    return motions.carry_motion(ROBOT, q_start, _place(), held, table=None, q_ready=q_ready,
                                obstacles=motions.Obstacles([]))


def test_a_straight_way_home_that_works_searches_no_route(tried):
    tried.passing = {"ready"}
    traj = _carry(profile_of(ROBOT).ready)
    assert traj.success and tried.searches == []
    assert len(tried.plans) == 1 and tried.plans[0][-2:] == ("ready", "home")


def test_the_searched_way_home_is_searched_once_after_the_fixed_ones_failed(tried):
    tried.passing = {"home1"}  # only the searched way home passes
    traj = _carry(None)
    assert traj.success and traj.names[-2:] == ("home1", "home")
    # the first way there with each way home, in order: straight, back through the start,
    # then the searched one, found once
    assert [p[-1] for p in tried.plans] == ["home", "home", "home"]
    assert tried.plans[1][-2] == "back" and tried.plans[2][-2] == "home1"
    assert len(tried.searches) == 1


def test_when_nothing_passes_every_pair_is_tried_and_each_failure_named(tried):
    traj = _carry(None)
    assert not traj.success
    # each way there with each of the three ways home, then the searched way there
    n_there = len(motions._ways_there(ROBOT, np.asarray(profile_of(ROBOT).ready) - 0.05,
                                      _place(), None))
    assert len(tried.plans) == 3 * n_there + 3
    assert len(tried.searches) == 2  # the way home once, the way there once
    assert traj.message.startswith("route 1: blocked: ") and "route 4: " in traj.message
