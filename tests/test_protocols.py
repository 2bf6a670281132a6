from types import SimpleNamespace

import numpy as np

from optgrasp.protocols import BoxLike, GraspLike, PlaneLike, RobotLike


def test_the_package_types_have_the_shapes_the_stages_accept(robot):
    from optgrasp.perception import perceive
    from optgrasp.perception.synthetic import make_scene, place

    cloud = make_scene([place("juice box", 0.40, -0.25, 0.3)],
                       camera_pose=robot.camera_pose(-0.3, 0.85), rng=1).cloud
    scene = perceive(cloud)
    assert isinstance(robot, RobotLike)
    assert isinstance(scene.plane, PlaneLike)
    assert all(isinstance(o, BoxLike) for o in scene.objects)


def test_objects_without_the_attributes_do_not_match():
    assert not isinstance(SimpleNamespace(frame=np.eye(4)), BoxLike)
    assert not isinstance(SimpleNamespace(q=np.zeros(7), success=True), GraspLike)
    assert isinstance(SimpleNamespace(q_pregrasp=0, q=0, q_lift=0, success=True), GraspLike)
