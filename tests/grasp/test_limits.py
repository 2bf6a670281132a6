from __future__ import annotations

import numpy as np
import pytest

from optgrasp.collision.obstacles import Obstacles
from optgrasp.collision.selfcollision import self_collision, self_contact
from optgrasp.grasp.gripper import JUSTINA_GRIPPER
from optgrasp.grasp.limits import Evaluation, GraspLimits, SelfLimit, TableLimit
from optgrasp.grasp.neighbours import NeighbourCheck
from optgrasp.grasp.target import grasp_target
from optgrasp.perception.synthetic import CATALOGUE


@pytest.fixture(scope="module")
def target(make_object):
    return grasp_target(make_object(CATALOGUE["juice box"].size, 0.36, -0.22, 0.6), None, None)


def _limits(robot, target, margin):
    neighbours = NeighbourCheck(robot, JUSTINA_GRIPPER, Obstacles(), 0.005, 0.005)
    return GraspLimits(TableLimit(robot, target, margin), neighbours, (SelfLimit(robot),))


def test_the_compiled_posture_and_the_numpy_one_give_the_same_reasons(robot, target):
    Q = robot.random_q(60, np.random.default_rng(3))
    table = TableLimit(robot, target, 0.3)        # high enough that many postures break it
    broken = 0
    for q, q_pre, q_lift in Q.reshape(20, 3, -1):
        compiled = _limits(robot, target, 0.3).evaluate(q, q_pre, q_lift)
        assert compiled.posture is not None
        numpy_only = Evaluation(robot, np.array((q, q_pre, q_lift)))
        assert numpy_only.posture is None
        np.testing.assert_allclose(compiled.tool, numpy_only.tool, atol=1e-12)
        why = table.why(q, q_pre, q_lift, evaluation=compiled)
        assert why == table.why(q, q_pre, q_lift, evaluation=numpy_only)
        broken += why.startswith("collides with the table: ")
    assert broken > 0


def test_a_posture_through_the_torso_is_named_from_the_exact_distances(robot, target):
    Q = robot.random_q(400, np.random.default_rng(4))
    inside = Q[int(np.argmin(self_collision(robot).distances(Q).distance))]
    limits = _limits(robot, target, 0.0)
    ev = limits.evaluate(inside, inside, inside)
    assert ev.posture.bounds.min() < 0.0        # the bounds let it through to coal
    why = SelfLimit(robot).why(inside, inside, inside, evaluation=ev)
    assert why == f"the arm would touch the robot itself: {self_contact(robot, [inside])}"
    assert " mm into " in why


def test_clear_bounds_mean_no_contact(robot, target):
    Q = robot.random_q(300, np.random.default_rng(5))
    limits, own = _limits(robot, target, 0.0), SelfLimit(robot)
    for q in Q[::3]:
        ev = limits.evaluate(q, q, q)
        if ev.posture.bounds.min() >= own.margin:
            assert self_contact(robot, [q]) == ""
            assert own.why(q, q, q, evaluation=ev) == ""
