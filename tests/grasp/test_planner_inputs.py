"""plan_grasp refuses a scene that is not a Scene instead of planning without a table."""

from __future__ import annotations

import pytest

from optgrasp.errors import InvalidInput
from optgrasp.grasp.planner import plan_grasp


@pytest.mark.parametrize("scene", ["table", 0.75, [0, 0, 1]])
def test_a_scene_that_is_not_a_scene_is_refused(robot, scene):
    with pytest.raises(InvalidInput, match=r"scene must be a Scene \(with \.plane\) or None, got"):
        plan_grasp(robot, object(), scene)


def test_min_lift_height_above_lift_height_is_refused():
    from optgrasp.grasp.settings import PlannerSettings

    with pytest.raises(InvalidInput, match=r"min_lift_height 0\.2 m must not exceed lift_height "
                                           r"0\.1 m"):
        PlannerSettings(min_lift_height=0.2)
    assert PlannerSettings(min_lift_height=0.1).min_lift_height == 0.1
