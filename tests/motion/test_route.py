from __future__ import annotations

import os
import re
import subprocess
import sys

import numpy as np
import pytest

from optgrasp.collision import geometry as col
from optgrasp.collision.geometry import arm_geometry
from optgrasp.errors import InvalidInput
from optgrasp.motion.route import RouteSettings, find_route
from optgrasp.motion.settings import MotionSettings
from optgrasp.motion.trajectory import plan_motion
from optgrasp.profile import JUSTINA_READY

from .conftest import dense_path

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
    return min(col.clearance(obstacle, geom.shapes, geom.poses(Q))[0]
               for Q in dense_path(geom, path, step))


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
    other = find_route(robot, Q_READY, Q_TOP, table=TABLE, settings=RouteSettings(seed=4))
    b = find_route(robot, Q_READY, Q_TOP, table=TABLE, settings=RouteSettings(seed=3))
    assert a.success and b.success and other.success
    np.testing.assert_array_equal(a.vias, b.vias)
    assert (a.nodes, a.lines) == (b.nodes, b.lines)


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
    assert r.message == "no route found within 5 s and 2 nodes (RRTConnect)"
    assert r.vias.shape == (0, robot.nq) and r.nodes >= 2


def test_the_time_budget_ends_the_search(robot):
    s = RouteSettings(time_budget=0.01, max_nodes=10**9, simplify_time=0.01)
    r = find_route(robot, Q_READY, Q_TOP, table=TABLE, settings=s)
    assert r.time_budget == 0.01 and r.planner == "RRTConnect"
    if not r.success:  # the budget ran out first (most machines)
        assert r.message == "no route found within 0.01 s and 1000000000 nodes (RRTConnect)"


def test_different_seeds_and_planners_all_give_clear_routes(robot):
    for planner, seed in (("RRTConnect", 1), ("RRT", 0), ("LBKPIECE1", 2)):
        # a generous budget: plain RRT needs about 950 nodes here, seconds on a loaded machine
        s = RouteSettings(planner=planner, seed=seed, time_budget=60.0, max_nodes=5000)
        r = find_route(robot, Q_READY, Q_TOP, table=TABLE, settings=s)
        assert r.success, (planner, r.message)
        path = [Q_READY, *r.vias, Q_TOP]
        assert _min_clearance(robot, path, TABLE) >= MotionSettings().table_margin - 1e-4
        assert r.length == pytest.approx(sum(np.linalg.norm(b - a)
                                             for a, b in zip(path[:-1], path[1:], strict=True)))


def test_a_goal_inside_the_object_is_refused_with_the_reason(robot):
    hand = robot.fk(Q_TOP)[:3, 3]
    box = (np.array([[1, 0, 0, hand[0]], [0, 1, 0, hand[1]], [0, 0, 1, hand[2]],
                     [0, 0, 0, 1.0]]), (0.05, 0.05, 0.05))
    r = find_route(robot, Q_READY, Q_TOP, table=TABLE, target=box)
    assert not r.success and r.nodes == 0
    assert r.message.startswith("the goal configuration is in collision: ")
    assert "from the object (margin 10.0 mm)" in r.message


def test_planning_prints_no_leak_warning_at_exit():
    code = ("import numpy as np\n"
            "from optgrasp.robot import load_robot\n"
            "from optgrasp.motion.route import find_route\n"
            f"TABLE = ({TABLE[0].tolist()}, {TABLE[1]})\n"
            f"r = find_route(load_robot(), {Q_READY.tolist()}, {Q_TOP.tolist()}, "
            "table=(np.array(TABLE[0]), TABLE[1]))\n"
            "assert r.success, r.message\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "leak" not in out.stderr, out.stderr


def test_without_ompl_the_module_says_how_to_install_it():
    code = ("import sys\nsys.modules['ompl'] = None\n"
            "import optgrasp.motion.route\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, timeout=120)
    assert out.returncode != 0
    assert "ImportError: optgrasp.motion.route needs OMPL's Python bindings (ompl 2.x): " \
           "pip install 'ompl>=2.0,<3'" in out.stderr


@pytest.mark.parametrize("kwargs, message", [
    ({"step": 0.0}, "RouteSettings.step must be a finite number > 0, got 0.0"),
    ({"resolution": float("nan")}, "RouteSettings.resolution must be a finite number > 0"),
    ({"max_nodes": 1}, "RouteSettings.max_nodes must be an integer >= 2, got 1"),
    ({"time_budget": 0.0}, "RouteSettings.time_budget must be a finite number > 0, got 0.0"),
    ({"time_budget": float("inf")}, "RouteSettings.time_budget must be a finite number > 0"),
    ({"simplify_time": -1.0}, "RouteSettings.simplify_time must be a finite number >= 0 (s), "
                              "got -1.0"),
    ({"planner": "RRT*"}, "RouteSettings.planner must be one of ('RRTConnect', 'RRT', "
                          "'LBKPIECE1'), got 'RRT*'"),
    ({"simplify": "smooth"}, "RouteSettings.simplify must be one of ('reduce', 'full', "
                             "'none'), got 'smooth'"),
    ({"seed": 0.5}, "RouteSettings.seed must be an integer in [0, 2**31), got 0.5"),
    ({"seed": -1}, "RouteSettings.seed must be an integer in [0, 2**31), got -1"),
])
def test_bad_settings(kwargs, message):
    with pytest.raises(InvalidInput, match=re.escape(message)):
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


def test_an_edge_check_asking_where_the_edge_stops_is_refused():
    from types import SimpleNamespace

    from optgrasp.motion.route import PLANNERS, _EdgeValidator

    whole = SimpleNamespace(checker=SimpleNamespace(line=lambda a, b: True), nq=1, accepted=0)
    state = [0.0]
    assert _EdgeValidator.checkMotion(whole, state, state) and whole.accepted == 1
    with pytest.raises(NotImplementedError, match=r"edges are checked whole: the planners of "):
        _EdgeValidator.checkMotion(whole, state, state, object())
    assert "KPIECE1" not in PLANNERS and "BKPIECE1" not in PLANNERS


def _held_clearance(robot, path, held, obstacle, step=0.002):
    """Densely sampled clearance (m) of the held box along the polyline ``path``."""
    geom = arm_geometry(robot)
    obstacle = col.as_obstacle(obstacle)
    return min(col.clearance(obstacle, (held,),
                             (geom.joint_frames(Q)[:, held.joint] @ held.placement)[:, None])[0]
               for Q in dense_path(geom, path, step))


def test_a_held_object_that_would_clip_the_table_edge_gets_a_route_around_it(robot):
    # a 4 cm box hanging 1 cm below the hand at the top-down pre-grasp, carried down past
    # the table's near edge: the arm alone may go straight, the box may not
    T = robot.fk(Q_TOP)
    frame = np.eye(4)
    frame[:3, 3] = T[:3, 3] - (0.0, 0.0, 0.03)
    held = col.attached_box(arm_geometry(robot), col.BoxObstacle(frame, np.array(
        [0.05, 0.05, 0.04])), Q_TOP)
    q_down = np.array([0.962, 0.315, -0.261, -0.429, 0.447, -1.35, 0.1])
    assert find_route(robot, Q_TOP, q_down, table=TABLE).vias.shape == (0, robot.nq)
    assert _held_clearance(robot, [Q_TOP, q_down], held, TABLE) < 0.0
    r = find_route(robot, Q_TOP, q_down, table=TABLE, held=held)
    assert r.success, r.message
    assert len(r.vias) >= 1
    path = [Q_TOP, *r.vias, q_down]
    assert _held_clearance(robot, path, held, TABLE) >= MotionSettings().table_margin - 1e-4
    assert _min_clearance(robot, path, TABLE) >= MotionSettings().table_margin - 1e-4


def test_a_held_shape_on_another_link_is_refused(robot):
    geom = arm_geometry(robot)
    box = col.BoxObstacle(robot.fk(Q_TOP), np.array([0.05, 0.05, 0.04]))
    wrong = col.attached_box(geom, box, Q_TOP)
    wrong = col.Shape(wrong.name, wrong.link, 0, wrong.placement, wrong.kind, wrong.half,
                      wrong.radius, wrong.geometry)
    with pytest.raises(InvalidInput, match="held must be a Shape attached to the arm's last"):
        find_route(robot, Q_TOP, Q_READY, table=TABLE, held=wrong)
