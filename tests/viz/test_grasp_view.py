"""Grasp candidates as ghost grippers coloured by cost, and the chosen grasp."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.errors import InvalidInput
from optgrasp.viz.colors import CHOSEN, COST_MAP, NO_COST, hex_color
from optgrasp.viz.grasp import GripperShape
from optgrasp.viz.scene import SceneView

ROOT = "/meshcat/optgrasp/grasps"


def color_of(view, path):
    return view.recorder.decoded(path)["object"]["object"]["materials"][0]["color"]


def transform(view, path):
    return np.array(view.recorder.decoded(path)["transform"]["matrix"]).reshape(4, 4).T


def test_gripper_geometry_in_the_tool_frame():
    g = GripperShape(finger_length=0.1, opening=0.08)
    parts = {name: (np.array(size), c) for name, size, c in g.parts()}
    for name, sign in (("finger_a", 1), ("finger_b", -1)):
        size, c = parts[name]
        assert c[1] == pytest.approx(sign * 0.04)
        assert c[2] + size[2] / 2 == pytest.approx(0.01)  # tips just past the grasp point
    # palm and stem sit behind the fingers, against the approach (z)
    assert parts["palm"][1][2] < parts["finger_a"][1][2] < 0.01
    assert parts["stem"][1][2] < parts["palm"][1][2]


def test_chosen_grasp_and_pregrasp(robot, standins):
    plan = standins.make_plan(robot, n_alternatives=0)
    view = SceneView()
    view.add_plan(plan)
    np.testing.assert_allclose(transform(view, f"{ROOT}/chosen"), plan.grasp_pose, atol=1e-9)
    np.testing.assert_allclose(transform(view, f"{ROOT}/pregrasp"), plan.pregrasp_pose, atol=1e-9)
    assert color_of(view, f"{ROOT}/chosen/palm") == hex_color(CHOSEN)
    assert view.recorder.decoded(f"{ROOT}/approach")["object"] is not None
    assert not any("/candidates/" in p for p in view.recorder.paths())


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(0, 100, allow_nan=False), min_size=2, max_size=12, unique=True),
       st.integers(1, 12))
def test_candidates_are_drawn_cheapest_first(robot, standins, costs, limit):
    base = standins.make_plan(robot, n_alternatives=0)
    alts = tuple(standins.Candidate(base.grasp_pose, c) for c in costs)
    view = SceneView()
    view.add_plan(replace(base, alternatives=alts), max_candidates=limit)
    drawn = sorted({p.split("/")[5] for p in view.recorder.paths() if "/candidates/" in p})
    assert len(drawn) == min(limit, len(costs))
    assert color_of(view, f"{ROOT}/candidates/000/palm") == hex_color(COST_MAP[0])
    if limit >= len(costs):
        assert color_of(view, f"{ROOT}/candidates/{len(costs) - 1:03d}/palm") == hex_color(COST_MAP[-1])


def test_candidates_without_cost_are_grey_and_last(robot, standins):
    base = standins.make_plan(robot, n_alternatives=0)
    alts = (standins.Candidate(base.grasp_pose, float("inf")),
            standins.Candidate(base.grasp_pose, 2.0), base.grasp_pose.copy())
    view = SceneView()
    view.add_plan(replace(base, alternatives=alts))
    assert color_of(view, f"{ROOT}/candidates/000/palm") == hex_color(COST_MAP[0])
    assert color_of(view, f"{ROOT}/candidates/001/palm") == hex_color(NO_COST)
    assert color_of(view, f"{ROOT}/candidates/002/palm") == hex_color(NO_COST)


def test_failed_plan_shows_its_candidates_only(robot, standins):
    base = standins.make_plan(robot, n_alternatives=3)
    view = SceneView()
    view.add_plan(replace(base, success=False, grasp_pose=None, pregrasp_pose=None, q=None))
    assert not any("/chosen" in p for p in view.recorder.paths())
    assert sum(p.endswith("/palm") for p in view.recorder.paths()) == 3


def test_nan_candidate_pose_is_named(robot, standins):
    base = standins.make_plan(robot, n_alternatives=3)
    P = base.alternatives[2].grasp_pose.copy()
    P[0, 3] = np.nan
    alts = base.alternatives[:2] + (standins.Candidate(P, 1.0),)
    with pytest.raises(InvalidInput, match=r"plan\.alternatives\[2\]\.grasp_pose contains NaN"):
        SceneView().add_plan(replace(base, alternatives=alts))


def test_bad_plan_fields_are_named(robot, standins):
    base = standins.make_plan(robot, n_alternatives=0)
    with pytest.raises(InvalidInput, match=r"plan\.grasp_pose must be a 4x4 pose, got shape \(3, 3\)"):
        SceneView().add_plan(replace(base, grasp_pose=np.eye(3)))
    P = base.pregrasp_pose.copy()
    P[2, 2] = np.inf
    with pytest.raises(InvalidInput, match=r"plan\.pregrasp_pose contains NaN or inf"):
        SceneView().add_plan(replace(base, pregrasp_pose=P))
    with pytest.raises(InvalidInput, match=r"plan\.alternatives\[0\] has neither \.grasp_pose nor \.pose"):
        SceneView().add_plan(replace(base, alternatives=("top",)))
    with pytest.raises(InvalidInput, match=r"plan\.alternatives\[0\]\.cost is not a number: 'cheap'"):
        SceneView().add_plan(replace(base, alternatives=(standins.Candidate(base.grasp_pose, "cheap"),)))
    with pytest.raises(InvalidInput, match="max_candidates must be an integer >= 1, got 0"):
        SceneView().add_plan(base, max_candidates=0)
