"""Grasp candidates as ghost grippers coloured by cost, and the chosen grasp."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.errors import InvalidInput
from optgrasp.viz.colors import CHOSEN, COST_MAP, NO_COST, hex_color
from optgrasp.viz.grasp import JUSTINA_SHAPE, GripperShape
from optgrasp.viz.scene import SceneView

ROOT = "/meshcat/optgrasp/grasps"


def color_of(view, path):
    return view.recorder.decoded(path)["object"]["object"]["materials"][0]["color"]


def transform(view, path):
    return np.array(view.recorder.decoded(path)["transform"]["matrix"]).reshape(4, 4).T


def test_gripper_geometry_in_the_tool_frame():
    g = replace(JUSTINA_SHAPE, finger_length=0.1, opening=0.08, finger_thickness=0.01,
                tip_offset=0.02)
    parts = {name: (np.array(size), c) for name, size, c in g.parts()}
    for name, sign in (("finger_a", 1), ("finger_b", -1)):
        size, c = parts[name]
        assert c[1] - sign * size[1] / 2 == pytest.approx(sign * 0.04)  # inner faces
        assert c[2] + size[2] / 2 == pytest.approx(0.02)  # tips past the grasp point
    # palm and stem sit behind the fingers, against the approach (z)
    palm_size, palm = parts["palm"]
    assert palm[2] + palm_size[2] / 2 == pytest.approx(0.02 - 0.1)
    assert parts["stem"][1][2] < palm[2]
    with pytest.raises(InvalidInput, match="GripperShape.opening must be a positive number"):
        replace(JUSTINA_SHAPE, opening=0.0)


def test_the_planners_gripper_is_drawn_as_it_is_modelled():
    from optgrasp.grasp.gripper import Gripper

    g = Gripper(max_opening=0.12, finger_length=0.1)
    shape = GripperShape.from_gripper(g)
    parts = {name: (np.array(size), c) for name, size, c in shape.parts()}
    boxes = [("palm", g.palm_box())] + list(zip(("finger_a", "finger_b"), g.finger_boxes(),
                                                strict=True))
    for name, (centre, half) in boxes:
        np.testing.assert_allclose(parts[name][1], centre)
        np.testing.assert_allclose(parts[name][0], 2 * half)
    with pytest.raises(InvalidInput, match="gripper must be a GripperShape or a Gripper, got str"):
        GripperShape.from_gripper("parallel")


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
    # a failed plan: the candidates alone set the colour scale
    view.add_plan(replace(base, success=False, alternatives=alts), max_candidates=limit)
    drawn = sorted({p.split("/")[5] for p in view.recorder.paths() if "/candidates/" in p})
    assert len(drawn) == min(limit, len(costs))
    assert color_of(view, f"{ROOT}/candidates/000/palm") == hex_color(COST_MAP[0])
    if limit >= len(costs):
        last = f"{ROOT}/candidates/{len(costs) - 1:03d}/palm"
        assert color_of(view, last) == hex_color(COST_MAP[-1])


def test_the_chosen_cost_anchors_the_colours(robot, standins):
    base = standins.make_plan(robot, n_alternatives=0)  # cost 1.0
    view = SceneView()
    view.add_plan(replace(base, alternatives=(standins.Candidate(base.grasp_pose, 3.0),)))
    assert color_of(view, f"{ROOT}/candidates/000/palm") == hex_color(COST_MAP[-1])
    with pytest.raises(InvalidInput, match="plan.cost is not a number: 'low'"):
        SceneView().add_plan(replace(base, cost="low", alternatives=base.alternatives + (
            standins.Candidate(base.grasp_pose, 3.0),)))


def test_a_plan_from_the_grasp_planner(robot, perceived):
    from optgrasp.grasp import plan_grasp

    plan = plan_grasp(robot, perceived.objects[0], scene=perceived)
    assert plan.success
    view = SceneView()
    view.add_plan(plan)
    np.testing.assert_allclose(transform(view, f"{ROOT}/chosen"), plan.grasp_pose, atol=1e-9)
    np.testing.assert_allclose(transform(view, f"{ROOT}/lift"), plan.lift_pose, atol=1e-9)
    assert view.recorder.decoded(f"{ROOT}/lift_path")["object"] is not None
    n = sum(p.endswith("/palm") and "/candidates/" in p for p in view.recorder.paths())
    assert n == min(len(plan.alternatives), 30)


def test_candidates_without_cost_are_grey_and_last(robot, standins):
    base = standins.make_plan(robot, n_alternatives=0)
    alts = (standins.Candidate(base.grasp_pose, float("inf")),
            standins.Candidate(base.grasp_pose, 2.0), base.grasp_pose.copy())
    view = SceneView()
    view.add_plan(replace(base, alternatives=alts))
    # dearer than the chosen grasp (cost 1.0): red
    assert color_of(view, f"{ROOT}/candidates/000/palm") == hex_color(COST_MAP[-1])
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
    with pytest.raises(InvalidInput, match=r"plan\.grasp_pose must be a 4x4 homogeneous transform, "
                                           r"got shape \(3, 3\)"):
        SceneView().add_plan(replace(base, grasp_pose=np.eye(3)))
    P = base.pregrasp_pose.copy()
    P[2, 2] = np.inf
    with pytest.raises(InvalidInput, match=r"plan\.pregrasp_pose contains NaN or inf"):
        SceneView().add_plan(replace(base, pregrasp_pose=P))
    with pytest.raises(InvalidInput,
                       match=r"plan\.alternatives\[0\] has neither \.grasp_pose nor \.pose"):
        SceneView().add_plan(replace(base, alternatives=("top",)))
    with pytest.raises(InvalidInput,
                       match=r"plan\.alternatives\[0\]\.cost is not a number: 'cheap'"):
        SceneView().add_plan(replace(base,
                                     alternatives=(standins.Candidate(base.grasp_pose, "cheap"),)))
    with pytest.raises(InvalidInput, match="max_candidates must be an integer >= 1, got 0"):
        SceneView().add_plan(base, max_candidates=0)
