from __future__ import annotations

import numpy as np
import pytest

from optgrasp.collision import geometry as col
from optgrasp.collision.checker import ArmChecker
from optgrasp.collision.geometry import arm_geometry
from optgrasp.collision.obstacles import Obstacles, box_obstacle
from optgrasp.errors import InvalidInput

from ..motion.conftest import OBJECT_CENTRE, OBJECT_EXTENTS, POSES

#: the lift and retreat poses 5 cm higher (IK solutions, checked against FK below)
Q_HIGH = {"lift": [0.237322, 0.68627, -0.70652, 1.856439, -0.900868, -0.72138, -1.570524],
          "retreat": [-0.102732, 0.721889, -0.582111, 2.110178, -1.055755, -0.766275,
                      -1.570622]}


def _box(centre, extents, name):
    F = np.eye(4)
    F[:3, 3] = centre
    return box_obstacle((F, extents), name=name)


@pytest.fixture(scope="module")
def carried(robot, scene_q):
    """The juice box held at the lift configuration, as a shape on the last joint."""
    lifted = np.eye(4)
    lifted[:3, 3] = OBJECT_CENTRE + [0, 0, 0.08]
    return col.attached_box(arm_geometry(robot), col.BoxObstacle(lifted, OBJECT_EXTENTS),
                            scene_q["lift"])


@pytest.fixture(scope="module")
def low_neighbour():
    """A 7 cm tall box under the carried object's way from the lift to the retreat."""
    return Obstacles([_box([0.35, -0.25, 0.785], [0.02, 0.04, 0.07], "neighbour")])


def test_table_and_target_as_before(robot, scene_q, table_plane, juice_box):
    c = ArmChecker(arm_geometry(robot), table=table_plane, target=juice_box)
    assert c.clear(scene_q["home"]) and c.why(scene_q["home"]) == ""
    # every shape, the fingers too, keeps the object margin
    assert not c.clear(scene_q["grasp"])
    assert "from the object (margin 10.0 mm)" in c.why(scene_q["grasp"])
    assert c.line(scene_q["home"], scene_q["pregrasp"]) and c.lines == 1


def test_a_neighbour_at_the_hand_is_named(robot, scene_q):
    hand = POSES["home"][:3, 3]
    obstacles = Obstacles([_box(hand + [-0.02, 0.06, 0.0], [0.02, 0.02, 0.02], "object 3")])
    c = ArmChecker(arm_geometry(robot), obstacles=obstacles)
    assert not c.clear(scene_q["home"])
    why = c.why(scene_q["home"])
    assert "from object 3 (margin 5.0 mm)" in why and "finger" in why
    assert not c.line(scene_q["pregrasp"], scene_q["home"])
    assert ArmChecker(arm_geometry(robot), obstacle_margin=0.0,
                      obstacles=obstacles).clear(scene_q["pregrasp"])


def test_a_held_object_that_sweeps_a_neighbour_needs_another_route(robot, scene_q, carried,
                                                                   low_neighbour):
    geom = arm_geometry(robot)
    for k, q in Q_HIGH.items():
        raised = POSES[k].copy()
        raised[2, 3] += 0.05
        np.testing.assert_allclose(robot.fk(np.array(q)), raised, atol=1e-3)
    holding = ArmChecker(geom, obstacles=low_neighbour, held=carried, obstacle_margin=0.01)
    empty = ArmChecker(geom, obstacles=low_neighbour, obstacle_margin=0.01)
    lift, retreat = scene_q["lift"], scene_q["retreat"]
    assert holding.clear(np.stack([lift, retreat]))
    assert empty.line(lift, retreat)  # the arm alone passes over it
    assert not holding.line(lift, retreat)
    why = holding.why(0.5 * (lift + retreat))
    assert why.startswith("carried_object is ") and "from neighbour (margin 10.0 mm)" in why
    # over the top: up, back, down
    high = [np.array(Q_HIGH["lift"]), np.array(Q_HIGH["retreat"])]
    path = [lift, *high, retreat]
    assert all(holding.line(a, b) for a, b in zip(path[:-1], path[1:], strict=True))


def test_the_held_object_keeps_the_finger_margin_to_the_table(robot, scene_q, carried):
    low = (np.array([0.0, 0.0, 1.0]), -0.827)  # a table 3 mm under the lifted box
    c = ArmChecker(arm_geometry(robot), table=low, held=carried, table_margin=0.004)
    assert "carried_object is" in c.why(scene_q["lift"])
    assert ArmChecker(arm_geometry(robot), table=low, held=carried,
                      table_margin=0.002).clear(scene_q["lift"])


def test_bad_arguments(robot, carried):
    geom = arm_geometry(robot)
    with pytest.raises(InvalidInput, match="geometry must be an ArmGeometry, got str"):
        ArmChecker("arm")
    with pytest.raises(InvalidInput, match="held must be a Shape attached to the arm's last"):
        ArmChecker(geom, held=geom.shapes[0])
    with pytest.raises(InvalidInput, match="obstacle_margin must be a finite length >= 0"):
        ArmChecker(geom, obstacle_margin=-0.01)
    with pytest.raises(InvalidInput, match="resolution must be > 0"):
        ArmChecker(geom, resolution=0.0)
    with pytest.raises(InvalidInput, match="obstacles must be an Obstacles"):
        ArmChecker(geom, obstacles="objects")
    with pytest.raises(InvalidInput, match="target frame"):
        ArmChecker(geom, target=(np.zeros((4, 4)), [0.1, 0.1, 0.1]))
    assert len(ArmChecker(geom, held=carried).shapes) == len(geom.shapes) + 1


def test_the_checker_refuses_the_arm_in_its_own_body_and_says_which_links(robot, scene_q):
    from optgrasp.collision.selfcollision import self_collision

    sc = self_collision(robot)
    Q = robot.random_q(400, np.random.default_rng(4))
    inside = Q[int(np.argmin(sc.distances(Q).distance))]
    assert sc.distances(inside).distance[0] < 0.0
    checker = ArmChecker(arm_geometry(robot), self_collision=sc)
    assert checker.clear(scene_q["home"]) and not checker.clear(inside)
    assert checker.why(inside) == sc.why(inside, checker.self_margin)
    assert " mm into " in checker.why(inside)
    assert not checker.line(scene_q["home"], inside)
    assert ArmChecker(arm_geometry(robot)).clear(inside)  # not asked to check itself
    with pytest.raises(InvalidInput, match="self_collision must be a SelfCollision or None"):
        ArmChecker(arm_geometry(robot), self_collision="yes")


def test_lines_are_checked_coarse_to_fine_over_every_step():
    from optgrasp.collision.checker import _coarse_to_fine

    for n in (1, 2, 3, 7, 16, 100):
        order = _coarse_to_fine(n)
        assert sorted(order.tolist()) == list(range(n))
        if n >= 4:  # the first quarter of the visits reaches both halves of the line
            first = order[: max(n // 4, 2)]
            assert first.min() < n / 2 <= first.max()
