"""One self-contained HTML file: offline, reproducible, of a sensible size."""

from __future__ import annotations

import base64
import re

import numpy as np
import pytest
import umsgpack

from optgrasp.errors import InvalidInput
from optgrasp.viz.export import export_html
from optgrasp.viz.scene import build_view


def packets(html: str) -> list[dict]:
    block = html[html.index("var packets = ["):html.index("];", html.index("var packets = ["))]
    return [umsgpack.unpackb(base64.b64decode(s))
            for s in re.findall(r'"([A-Za-z0-9+/=]+)"', block)]


@pytest.fixture(scope="module")
def demo(tmp_path_factory, robot, synthetic, perceived, plan, trajectory):
    path = tmp_path_factory.mktemp("export") / "demo.html"
    res = export_html(path, robot=robot, scene=perceived, cloud=synthetic.cloud, plan=plan,
                      trajectory=trajectory)
    return res, path.read_text(encoding="utf-8")


def test_the_page_is_self_contained(demo):
    res, html = demo
    assert res.size_bytes == len(html.encode("utf-8"))
    assert "<script src" not in html and "<link" not in html
    urls = set(re.findall(r"(?:https?|wss?)://[^\s\"')]+", html))
    # an XML namespace, and the websocket of viewer.connect(), which the page never calls
    assert urls <= {"http://www.w3.org/1999/xhtml", "ws://${location.host}`"}, urls
    boot = html[html.rindex("<script>"):]
    assert "new MeshCat.Viewer" in boot and "connect" not in boot


def test_the_page_holds_the_whole_scene(demo):
    res, html = demo
    cmds = packets(html)
    paths = {c["path"] for c in cmds}
    for p in ("/meshcat/optgrasp/robot/right_arm_j7", "/meshcat/optgrasp/cloud",
              "/meshcat/optgrasp/table", "/meshcat/optgrasp/objects/00/shape",
              "/meshcat/optgrasp/grasps/chosen", "/meshcat/optgrasp/grasps/candidates/000/palm",
              "/Cameras/default/rotated/<object>"):
        assert p in paths, p
    assert cmds[-1]["type"] == "set_animation"
    assert res.n_frames == 61 and res.duration == pytest.approx(2.0)
    assert res.n_points == 40_000


def test_size_is_reasonable_and_follows_max_points(demo, tmp_path, synthetic):
    res, _ = demo
    assert res.size_bytes < 2.5e6
    small = export_html(tmp_path / "small.html", cloud=synthetic.cloud, max_points=5_000)
    large = export_html(tmp_path / "large.html", cloud=synthetic.cloud, max_points=40_000)
    # 15 bytes a point (float32 xyz + uint8 rgb), base64-encoded
    per_point = (large.size_bytes - small.size_bytes) / 35_000
    assert 19 < per_point < 21
    assert small.n_points == 5_000


def test_export_is_reproducible(tmp_path, robot, perceived, plan):
    a = export_html(tmp_path / "a.html", robot=robot, scene=perceived, plan=plan)
    b = export_html(tmp_path / "b.html", robot=robot, scene=perceived, plan=plan)
    assert a.path.read_bytes() == b.path.read_bytes()


def test_missing_directory_is_a_clear_error(tmp_path, plan):
    target = tmp_path / "nope" / "scene.html"
    with pytest.raises(InvalidInput,
                       match=r"cannot write .*scene\.html.*: directory .*nope.* does not exist"):
        export_html(target, plan=plan)
    assert not target.parent.exists()


def test_a_directory_is_not_a_file(tmp_path, plan):
    with pytest.raises(InvalidInput, match="is a directory; give a file name"):
        export_html(tmp_path, plan=plan)


def test_nothing_to_show(tmp_path):
    with pytest.raises(InvalidInput, match="nothing to show"):
        export_html(tmp_path / "x.html")
    assert not (tmp_path / "x.html").exists()


def test_bad_inputs_write_nothing(tmp_path, robot, standins):
    q = np.zeros((3, robot.nq))
    q[1, 4] = np.nan
    bad = standins.ArrayTrajectory(np.array([0.0, 0.5, 1.0]), q)
    with pytest.raises(InvalidInput,
                       match=r"sample 1 \(t = 0\.500 s\) is nan for joint 'right_arm_j5'"):
        export_html(tmp_path / "t.html", robot=robot, trajectory=bad)
    with pytest.raises(InvalidInput, match="a trajectory needs a robot"):
        export_html(tmp_path / "t.html", trajectory=bad)
    with pytest.raises(InvalidInput, match="q= needs a robot"):
        export_html(tmp_path / "t.html", plan=standins.make_plan(robot), q=np.zeros(7))
    assert not (tmp_path / "t.html").exists()


def test_robot_pose_defaults(robot, plan, trajectory):
    assert np.array_equal(build_view(robot=robot, plan=plan).q, plan.q)
    assert np.allclose(build_view(robot=robot, trajectory=trajectory).q, trajectory.q0)
    assert np.array_equal(build_view(robot=robot).q, np.zeros(robot.nq))
    q = np.full(robot.nq, 0.2)
    assert np.array_equal(build_view(robot=robot, plan=plan, q=q).q, q)


def test_explicit_camera(robot):
    view = build_view(robot=robot, camera_target=[0.5, 0, 0.8], camera_eye=[1.5, -1, 1.5])
    root = view.recorder.decoded("/meshcat/optgrasp")["transform"]["matrix"]
    assert root[12:15] == pytest.approx([-0.5, 0, -0.8])
    cam = view.recorder.decoded("/Cameras/default/rotated/<object>")["properties"][0]
    # eye - target (1, -1, 0.7) in the camera's y-up frame
    assert cam["value"] == pytest.approx([1.0, 0.7, 1.0])
    with pytest.raises(InvalidInput, match="camera eye .* coincides with the target"):
        build_view(robot=robot, camera_target=[1, 1, 1], camera_eye=[1, 1, 1])
    with pytest.raises(InvalidInput, match="camera target contains NaN"):
        build_view(robot=robot, camera_target=[np.nan, 1, 1], camera_eye=[1, 1, 1])


def test_wrong_kinds_of_input_are_named(tmp_path, synthetic, perceived):
    with pytest.raises(InvalidInput, match="path must be a file path, got 123"):
        export_html(123, scene=perceived)
    with pytest.raises(InvalidInput,
                       match=r"scene must have \.plane and \.objects .* got PointCloud"):
        export_html(tmp_path / "a.html", scene=synthetic.cloud)
    with pytest.raises(InvalidInput,
                       match=r"plan must have \.grasp_pose or \.alternatives .* got Scene"):
        export_html(tmp_path / "a.html", plan=perceived)
    with pytest.raises(InvalidInput, match=r"cloud must have \.points .* got Scene"):
        export_html(tmp_path / "a.html", cloud=perceived)
    with pytest.raises(InvalidInput, match="robot must be an optgrasp Robot"):
        export_html(tmp_path / "a.html", robot="justina")
    assert not (tmp_path / "a.html").exists()


def test_camera_data_and_a_plan_need_the_camera_pose(tmp_path, plan):
    from optgrasp.perception.cloud import PointCloud

    cloud = PointCloud(points=np.ones((4, 3), dtype=np.float32), frame="camera")
    with pytest.raises(InvalidInput, match="cloud is in the camera frame and the view holds "
                                           "base-frame items"):
        export_html(tmp_path / "a.html", cloud=cloud, plan=plan)
    view = build_view(cloud=cloud)
    with pytest.raises(InvalidInput, match="the plan's poses are in the robot's base frame"):
        view.add_plan(plan)
    res = export_html(tmp_path / "a.html", cloud=cloud, plan=plan, T_base_camera=np.eye(4))
    assert res.n_points == 4


def test_a_real_scene_perceived_from_a_kinect_cloud(tmp_path, shared_data):
    from optgrasp.perception import load_cloud, perceive

    cloud = load_cloud(shared_data / "mosd" / "learn" / "learn33.pcd")
    scene = perceive(cloud)
    assert scene.frame == "camera" and scene.objects
    res = export_html(tmp_path / "real.html", scene=scene, cloud=cloud)
    cmds = packets(res.path.read_text(encoding="utf-8"))
    shapes = [c for c in cmds if c["type"] == "set_object"
              and c["path"].startswith("/meshcat/optgrasp/objects/")
              and c["path"].endswith("/shape")]
    assert len(shapes) == len(scene.objects)
    kinds = {c["object"]["geometries"][0]["type"] for c in shapes}
    assert kinds <= {"BoxGeometry", "CylinderGeometry"}
    assert ("CylinderGeometry" in kinds) == any(o.shape == "cylinder" for o in scene.objects)
    assert res.size_bytes < 2e6
