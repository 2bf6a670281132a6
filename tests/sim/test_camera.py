import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("mujoco")

from optgrasp.errors import InvalidInput  # noqa: E402
from optgrasp.perception import perceive  # noqa: E402
from optgrasp.perception.synthetic import DepthNoise, make_scene, place  # noqa: E402
from optgrasp.robot import load_robot  # noqa: E402
from optgrasp.sim.camera import DEFAULT_TILT, Kinect  # noqa: E402
from optgrasp.sim.scene import build_scene, place_object, reset  # noqa: E402

ROBOT = load_robot()
SCENES = {name: build_scene(ROBOT, name) for name in ("juice box", "chocolate bar", "milk drink")}
CAMS = {name: Kinect(sim) for name, sim in SCENES.items()}
EXACT = {name: Kinect(sim, noise=None) for name, sim in SCENES.items()}


def _setup(name, x, y, yaw, cams=CAMS, pan=0.0, tilt=DEFAULT_TILT):
    sim = SCENES[name]
    place_object(sim, x, y, yaw)
    reset(sim, np.zeros(ROBOT.nq))
    cams[name].look(pan, tilt)
    return sim, cams[name]


@settings(max_examples=5, deadline=None)
@given(st.floats(-0.3, 0.3), st.floats(0.6, 1.0))
def test_camera_pose_is_the_robots(pan, tilt):
    _, cam = _setup("juice box", 0.4, -0.2, 0.0, pan=pan, tilt=tilt)
    np.testing.assert_allclose(cam.pose(), ROBOT.camera_pose(pan, tilt), atol=1e-9)


@settings(max_examples=4, deadline=None)
@given(st.sampled_from(sorted(SCENES)), st.floats(0.38, 0.45), st.floats(-0.3, -0.1),
       st.floats(-math.pi / 2, math.pi / 2))
def test_perception_finds_the_table_and_the_object(name, x, y, yaw):
    # x from 0.38 m: nearer, a long object leaves the bottom of the image at this tilt
    sim, cam = _setup(name, x, y, yaw)
    cap = cam.capture(rng=1)
    assert cap.cloud.frame == "camera" and cap.cloud.points.shape == (480, 640, 3)
    scene = perceive(cap.cloud.transform(cap.T_base_camera))
    angle = math.degrees(math.acos(min(1.0, abs(scene.plane.normal[2]))))
    assert angle < 1.0
    centre = sim.object_pose()[:3, 3]
    d = [np.linalg.norm(o.box_centre - centre) for o in scene.objects]
    assert min(d) < 0.01


def test_exact_depth_agrees_with_the_synthetic_renderer():
    # two independent ray casters (MuJoCo's and perception's) of the same table and box
    name, x, y, yaw = "juice box", 0.42, -0.18, 0.3
    _, cam = _setup(name, x, y, yaw, cams=EXACT)
    cap = cam.capture()
    syn = make_scene([place(name, x, y, yaw)], camera_pose=cap.T_base_camera, noise=None,
                     frame="camera")
    both = (cap.labels == syn.labels) & np.isin(cap.labels, (1, 20))
    assert both.sum() > 200_000 and (cap.labels == 20).sum() > 3000
    np.testing.assert_allclose(cap.cloud.points[both], syn.cloud.points[both], atol=1e-5)


def test_noise_is_the_synthetic_model_and_seeded():
    _, cam = _setup("juice box", 0.4, -0.2, 0.0)
    a, b = cam.capture(rng=3), cam.capture(rng=3)
    np.testing.assert_array_equal(a.cloud.points, b.cloud.points)
    assert not np.array_equal(a.cloud.points, cam.capture(rng=4).cloud.points, equal_nan=True)
    model = DepthNoise(quantise=False, edge_jump=1e9)
    gauss = Kinect(SCENES["juice box"], noise=model).capture(rng=5)
    exact = EXACT["juice box"].capture()
    z = exact.cloud.points[..., 2]
    ok = np.isfinite(z)
    np.testing.assert_array_equal(ok, np.isfinite(gauss.cloud.points[..., 2]))
    scaled = (gauss.cloud.points[..., 2][ok] - z[ok]) / (model.a + model.b * (z[ok] - 0.4) ** 2)
    assert abs(np.mean(scaled)) < 0.02 and 0.97 < np.std(scaled) < 1.03


def test_bad_inputs_name_the_value():
    cam = CAMS["juice box"]
    with pytest.raises(InvalidInput, match="pan=2.0"):
        cam.look(2.0, 0.8)
    with pytest.raises(InvalidInput, match="noise must be a DepthNoise or None, got str"):
        Kinect(SCENES["juice box"], noise="kinect")
