"""The exported page rendered by a real headless browser (Chromium, software WebGL)."""

from __future__ import annotations

import numpy as np

from optgrasp.viz.export import export_html

#: meshcat's "Open Controls" bar (black) spans the top 20 rows on the right.
BAR = 30


def body(img: np.ndarray) -> np.ndarray:
    return img[BAR:]


def test_robot_table_and_objects_are_in_the_picture(tmp_path, screenshot, standins, robot,
                                                    synthetic, perceived):
    with_robot = tmp_path / "robot.html"
    without = tmp_path / "scene.html"
    export_html(with_robot, robot=robot, scene=perceived, cloud=synthetic.cloud, q=standins.Q_GRASP)
    export_html(without, scene=perceived, cloud=synthetic.cloud)
    img, ctrl = body(screenshot(with_robot)), body(screenshot(without))
    for im in (img, ctrl):
        assert im.std() > 20, "blank page"
        assert len(np.unique(im.reshape(-1, 3)[::7], axis=0)) > 200, "flat picture"
    orange, dark = standins.orange_mask(img).sum(), standins.dark_mask(img).sum()
    # the fingers and the servo boxes, absent from the same scene without the robot
    assert orange > 150, orange
    assert dark > 10_000, dark
    assert standins.orange_mask(ctrl).sum() < 30
    assert standins.dark_mask(ctrl).sum() < 1_000
    # the default camera frames the arm: servo pixels spread over the picture's middle
    rows, cols = np.nonzero(standins.dark_mask(img))
    assert 0.2 * img.shape[0] < np.median(rows) < 0.8 * img.shape[0]
    assert 0.2 * img.shape[1] < np.median(cols) < 0.8 * img.shape[1]


def test_grasps_are_drawn(tmp_path, screenshot, robot, plan):
    path = tmp_path / "plan.html"
    export_html(path, plan=plan)
    img = body(screenshot(path)).astype(int)
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    green = (g > 120) & (g - r > 50) & (g - b > 40)
    red = (r > 120) & (r - g > 70) & (r - b > 70)
    assert green.sum() > 500  # the chosen grasp and the cheapest candidates
    assert red.sum() > 50  # the dearest candidates


def test_the_trajectory_plays(tmp_path, screenshot, standins, robot, perceived):
    # half a second from hanging to the grasp, then held there for a minute
    t = np.concatenate([np.linspace(0.0, 0.5, 16), [60.0]])
    s = np.clip(t / 0.5, 0.0, 1.0)[:, None]
    traj = standins.ArrayTrajectory(t, s * standins.Q_GRASP)
    camera = {"camera_target": [0.35, -0.25, 0.85], "camera_eye": [0.95, -1.2, 1.3]}
    pages = {}
    for name, kw in (("moving", {"trajectory": traj}), ("start", {"q": np.zeros(robot.nq)}),
                     ("end", {"q": standins.Q_GRASP})):
        pages[name] = tmp_path / f"{name}.html"
        export_html(pages[name], robot=robot, scene=perceived, **kw, **camera)

    def changed(a: np.ndarray, b: np.ndarray) -> int:
        return int((np.abs(a.astype(int) - b.astype(int)).sum(axis=2) > 30).sum())

    moved = body(screenshot(pages["moving"]))
    start, end = body(screenshot(pages["start"])), body(screenshot(pages["end"]))
    assert changed(start, end) > 3_000
    # after the motion the animated arm looks like the arm drawn at the last configuration
    assert changed(moved, end) < 0.05 * changed(start, end)


def test_a_real_kinect_cloud_in_its_colours(tmp_path, screenshot, shared_data):
    from optgrasp.perception import load_cloud
    from optgrasp.perception.cloud import PointCloud

    cloud = load_cloud(shared_data / "mosd" / "learn" / "learn0.pcd")
    assert cloud.colors is not None and cloud.frame == "camera"
    coloured, plain = tmp_path / "kinect.html", tmp_path / "plain.html"
    res = export_html(coloured, cloud=cloud, max_points=30_000)
    export_html(plain, cloud=PointCloud(points=cloud.points, frame="camera"), max_points=30_000)
    assert res.n_points == 30_000 and res.size_bytes < 2e6

    def saturated(img: np.ndarray) -> int:
        px = img.reshape(-1, 3).astype(int)
        return int(((px.max(axis=1) - px.min(axis=1)) > 100).sum())

    img, ctrl = body(screenshot(coloured)), body(screenshot(plain))
    for im in (img, ctrl):
        px = im.reshape(-1, 3).astype(float)
        bg = np.median(np.concatenate([px[:2000], px[-2000:]]), axis=0)
        assert (np.abs(px - bg).sum(axis=1) > 60).mean() > 0.1, "the cloud fills little of the view"
    # the boxes' printed colours (saturated reds and blues) come through; the height
    # colour map of the same points has none: both pictures share only the base axes'
    # red, green and blue lines (same points, same camera)
    assert saturated(img) - saturated(ctrl) > 1000, (saturated(img), saturated(ctrl))
