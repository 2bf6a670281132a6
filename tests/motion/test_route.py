from __future__ import annotations

import numpy as np
import pytest

from optgrasp.collision import geometry as col
from optgrasp.collision.geometry import arm_geometry
from optgrasp.errors import InvalidInput
from optgrasp.motion.route import RouteSettings, find_route
from optgrasp.motion.settings import MotionSettings
from optgrasp.motion.trajectory import plan_motion
from optgrasp.profile import JUSTINA_READY

# A table top 0.75 m up as a box, and a top-down pre-grasp over it whose straight
# joint-space line from the ready posture sweeps the hand ~65 mm under the top.
TABLE = (np.array([[1, 0, 0, 0.70], [0, 1, 0, -0.20], [0, 0, 1, 0.73], [0, 0, 0, 1.0]]),
         (0.60, 1.00, 0.04))
Q_READY = np.array(JUSTINA_READY)
Q_TOP = np.array([1.405, 0.235, -0.074, -0.523, 0.143, -1.152, -0.002])


def _min_clearance(robot, path, obstacle, step=0.002):
    """Densely sampled clearance (m) of every arm shape along the polyline ``path``."""
    geom = arm_geometry(robot)
    obstacle = col.as_obstacle(obstacle)
    reach = geom.reach()
    worst = np.inf
    for qa, qb in zip(path[:-1], path[1:], strict=True):
        n = int(np.ceil(np.abs(qb - qa) @ reach / step)) + 1
        Q = qa + np.linspace(0, 1, n + 1)[:, None] * (qb - qa)
        worst = min(worst, col.clearance(obstacle, geom.shapes, geom.poses(Q))[0])
    return worst


def test_a_clear_straight_line_needs_no_via(robot):
    q = Q_READY.copy()
    q[0] += 0.3
    r = find_route(robot, Q_READY, q, table=TABLE)
    assert r.success and r.message == ""
    assert r.vias.shape == (0, robot.nq)


def test_route_around_the_table_is_clear_where_the_straight_line_is_not(robot):
    assert _min_clearance(robot, [Q_READY, Q_TOP], TABLE) < -0.03
    r = find_route(robot, Q_READY, Q_TOP, table=TABLE)
    assert r.success, r.message
    assert 1 <= len(r.vias) <= 4
    path = [Q_READY, *r.vias, Q_TOP]
    assert _min_clearance(robot, path, TABLE) >= MotionSettings().table_margin - 1e-4
    assert all(robot.within_limits(q) for q in r.vias)
    # the trajectory through the vias follows the same lines and passes the check
    traj = plan_motion(robot, Q_READY, list(r.vias) + [Q_TOP], table=TABLE)
    assert traj.success, traj.message


def test_route_is_repeatable_for_a_seed(robot):
    a = find_route(robot, Q_READY, Q_TOP, table=TABLE, settings=RouteSettings(seed=3))
    b = find_route(robot, Q_READY, Q_TOP, table=TABLE, settings=RouteSettings(seed=3))
    np.testing.assert_array_equal(a.vias, b.vias)


def test_an_end_in_collision_is_reported(robot):
    low = (np.array([[1, 0, 0, 0.70], [0, 1, 0, -0.20], [0, 0, 1, 0.95], [0, 0, 0, 1.0]]),
           (0.60, 1.00, 0.04))
    r = find_route(robot, Q_READY, Q_TOP, table=low)
    assert not r.success
    assert r.message.startswith("the goal configuration is in collision: ")
    assert "from the table (margin 10.0 mm)" in r.message


def test_a_search_out_of_nodes_fails_with_the_reason(robot):
    r = find_route(robot, Q_READY, Q_TOP, table=TABLE, settings=RouteSettings(max_nodes=2))
    assert not r.success
    assert r.message == "no route found within 2 nodes"


@pytest.mark.parametrize("kwargs, message", [
    ({"step": 0.0}, "RouteSettings.step must be a finite number > 0, got 0.0"),
    ({"resolution": float("nan")}, "RouteSettings.resolution must be a finite number > 0"),
    ({"max_nodes": 1}, "RouteSettings.max_nodes must be an integer >= 2, got 1"),
    ({"goal_bias": 1.5}, "RouteSettings.goal_bias must be in [0, 1], got 1.5"),
    ({"seed": 0.5}, "RouteSettings.seed must be an integer, got 0.5"),
])
def test_bad_settings(kwargs, message):
    with pytest.raises(InvalidInput, match=message.replace("[", r"\[").replace("]", r"\]")):
        RouteSettings(**kwargs)


def test_bad_ends_and_arguments(robot):
    q_out = Q_READY.copy()
    q_out[1] = 3.0
    with pytest.raises(InvalidInput, match="q_to is outside the joint limits"):
        find_route(robot, Q_READY, q_out)
    with pytest.raises(InvalidInput, match="q_from"):
        find_route(robot, np.zeros(3), Q_TOP)
    with pytest.raises(InvalidInput, match="motion must be a MotionSettings, got dict"):
        find_route(robot, Q_READY, Q_TOP, motion={})
    with pytest.raises(InvalidInput, match="settings must be a RouteSettings, got int"):
        find_route(robot, Q_READY, Q_TOP, settings=3)
