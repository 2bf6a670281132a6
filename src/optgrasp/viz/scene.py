"""Build a 3-D scene of the pipeline: robot, cloud, table, objects, grasps, trajectory.

:class:`SceneView` records meshcat commands (no server is started); the
recording is exported to one HTML file (:func:`optgrasp.viz.export.export_html`)
or replayed into a live viewer (:func:`optgrasp.viz.export.show`).

The viewer's frame is the robot's base frame (z up). Data in the camera's
optical frame needs ``T_base_camera`` (the optical frame's pose in the base
frame, e.g. ``robot.camera_pose(pan, tilt)``) when a robot is drawn; without
a robot it is shown turned z-up (optical z forward -> x, x right -> -y,
y down -> -z).
"""

from __future__ import annotations

from typing import Any

import meshcat
import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgrasp.errors import InvalidInput
from optgrasp.viz import camera, checks, shapes
from optgrasp.viz.animation import DEFAULT_FPS, robot_animation, sample_trajectory
from optgrasp.viz.grasp import JUSTINA_SHAPE, MAX_CANDIDATES, draw_plan
from optgrasp.viz.perception import MAX_POINTS, draw_cloud, draw_object, draw_table
from optgrasp.viz.recorder import SceneRecorder
from optgrasp.viz.robot import RobotView, check_robot

#: Pose of the optical frame in the z-up frame used to show camera data without a robot.
OPTICAL_TO_VIEW = np.array([[0.0, 0, 1, 0], [-1, 0, 0, 0], [0, -1, 0, 0], [0, 0, 0, 1]])
#: Camera direction (target -> eye) for such data: from the sensor's side, a little above.
SENSOR_VIEW = np.array([-1.0, 0.0, 0.3])
ROOT = "optgrasp"


class SceneView:
    """A meshcat scene under construction. ``vis`` is meshcat's ``Visualizer`` over a
    :class:`SceneRecorder`; every ``add_*`` draws under ``/meshcat/optgrasp/...``."""

    def __init__(self) -> None:
        shapes.reset_ids()
        self.recorder = SceneRecorder()
        self.vis = meshcat.Visualizer(window=self.recorder)
        self.root = self.vis[ROOT]
        self.robot_view: RobotView | None = None
        self.q: NDArray[np.float64] | None = None
        self.n_points = 0
        self.n_frames = 0
        self.duration = 0.0
        self._focus: list[NDArray[np.float64]] = []
        self._cloud_box = np.zeros((0, 3))
        self._direction = camera.VIEW_DIRECTION
        self._optical = False  # camera-frame data shown without its pose
        self._base_content = False  # items that are in the robot's base frame
        camera.set_background(self.vis)
        camera.hide_helpers(self.vis)
        self.root["base_axes"].set_object(shapes.triad(0.2))

    # -- frames ----------------------------------------------------------------------------
    def data_transform(self, frame: Any, T_base_camera: ArrayLike | None,
                       what: str) -> NDArray[np.float64]:
        """Pose of a data frame (``"base"`` or ``"camera"``) in the viewer's frame."""
        if frame in (None, "base"):
            return np.eye(4)
        if frame != "camera":
            raise InvalidInput(f"{what}.frame must be 'base' or 'camera', got {frame!r}")
        if T_base_camera is not None:
            return checks.pose(T_base_camera, "T_base_camera")
        if self.robot_view is not None:
            raise InvalidInput(f"{what} is in the camera frame: pass T_base_camera= (the "
                               "optical frame's pose in the robot base frame, e.g. "
                               "robot.camera_pose(pan, tilt))")
        if self._base_content:
            raise InvalidInput(f"{what} is in the camera frame and the view holds base-frame "
                               "items (a plan): pass T_base_camera=")
        self._direction = SENSOR_VIEW
        self._optical = True
        return OPTICAL_TO_VIEW

    # -- content ---------------------------------------------------------------------------
    def add_robot(self, robot: Any, q: ArrayLike | None = None,
                  locked: dict[str, float] | None = None, geometry: str = "visual") -> RobotView:
        """The robot at arm configuration ``q`` (rad; default zeros clipped to the limits),
        drawn from its URDF's ``geometry`` ("visual" or "collision")."""
        check_robot(robot)
        view = RobotView(robot, locked, geometry)
        if q is None:
            q = np.clip(np.zeros(robot.nq), robot.lower, robot.upper)
        self.q = robot.check_q(q)
        view.draw(self.root["robot"], self.q)
        self.robot_view = view
        self._focus.append(view.key_points(self.q))
        return view

    def add_cloud(self, cloud: Any, T_base_camera: ArrayLike | None = None,
                  max_points: int = MAX_POINTS, point_size: float = 0.005) -> None:
        """The cloud's points in their colours (at most ``max_points``)."""
        T = self.data_transform(getattr(cloud, "frame", "base"), T_base_camera, "cloud")
        self._cloud_box, self.n_points = draw_cloud(self.root["cloud"], cloud, T, max_points,
                                                    point_size)

    def add_scene(self, scene: Any, cloud: Any = None,
                  T_base_camera: ArrayLike | None = None) -> None:
        """The table patch and each object's box and frame (objects' own points too when
        there is no cloud)."""
        if not (hasattr(scene, "plane") or hasattr(scene, "objects")):
            raise InvalidInput("scene must have .plane and .objects (a perception Scene), got "
                               f"{type(scene).__name__}")
        T = self.data_transform(getattr(scene, "frame", "base"), T_base_camera, "scene")
        objects = list(getattr(scene, "objects", None) or ())
        corners = [draw_object(self.root["objects"][f"{i:02d}"], o, T, i,
                               with_points=cloud is None) for i, o in enumerate(objects)]
        plane = getattr(scene, "plane", None)
        if plane is not None:
            if cloud is not None and \
                    getattr(cloud, "frame", "base") != getattr(scene, "frame", "base"):
                raise InvalidInput(f"cloud.frame {cloud.frame!r} differs from scene.frame "
                                   f"{scene.frame!r}; the plane's inliers index the scene's cloud")
            near = [c.mean(axis=0) for c in corners]
            table = draw_table(self.root["table"], plane, T, cloud, near)
            if not corners:
                self._focus.append(table)
        self._focus.extend(corners)

    def add_plan(self, plan: Any, gripper: Any = JUSTINA_SHAPE,
                 max_candidates: int = MAX_CANDIDATES) -> None:
        """Grasp candidates as ghosts coloured by cost, and the chosen grasp (base frame);
        ``gripper`` a :class:`GripperShape` or a planner's ``Gripper``."""
        if self._optical:
            raise InvalidInput("the plan's poses are in the robot's base frame but the view shows "
                               "camera-frame data without its pose: pass T_base_camera=")
        self._base_content = True
        self._focus.append(draw_plan(self.root["grasps"], plan, gripper, max_candidates))

    def add_trajectory(self, trajectory: Any, fps: float = DEFAULT_FPS, loop: bool = True) -> None:
        """Animate the drawn robot along ``trajectory`` (needs :meth:`add_robot` first)."""
        if self.robot_view is None:
            raise InvalidInput("a trajectory needs a robot: pass robot= (or call add_robot first)")
        view = self.robot_view
        samples = sample_trajectory(trajectory, view.robot.nq, view.robot.joint_names, fps)
        anim = robot_animation(view, self.root["robot"], samples, fps)
        self.vis.set_animation(anim, play=True, repetitions=1_000_000 if loop else 1)
        self.n_frames = samples.t.size
        self.duration = float(samples.t[-1] - samples.t[0])
        step = max(1, samples.t.size // 20)
        self._focus.append(np.array([view.tool_pose(q)[:3, 3] for q in samples.q[::step]]))

    # -- camera ----------------------------------------------------------------------------
    def focus_points(self) -> NDArray[np.float64]:
        """Points (N, 3) the default camera keeps in view: the robot's arm and head, the
        objects (or the table without objects), the grasps and the tool's path; the
        cloud's extent only when nothing else is drawn."""
        focus = self._focus if self._focus else [self._cloud_box]
        pts = [np.asarray(p, dtype=float).reshape(-1, 3) for p in focus]
        return np.concatenate(pts) if pts else np.zeros((0, 3))

    def set_camera(self, target: ArrayLike | None = None, eye: ArrayLike | None = None) -> None:
        """Aim the camera; defaults frame the drawn items from the robot's front right, above
        (camera data without a robot: from the sensor's side)."""
        if target is None or eye is None:
            t, e = camera.fit_camera(self.focus_points(), self._direction)
            target = t if target is None else target
            eye = e if eye is None else eye
        camera.set_camera(self.vis, self.root, target, eye)


def build_view(robot: Any = None, scene: Any = None, cloud: Any = None, plan: Any = None,
               trajectory: Any = None, *, q: ArrayLike | None = None,
               T_base_camera: ArrayLike | None = None, max_points: int = MAX_POINTS,
               fps: float = DEFAULT_FPS, camera_target: ArrayLike | None = None,
               camera_eye: ArrayLike | None = None, geometry: str = "visual",
               gripper: Any = None) -> SceneView:
    """One scene with whatever is given. The robot (its URDF's ``geometry``, "visual" or
    "collision") stands at ``q``, else at the trajectory's start, else at ``plan.q`` of a
    successful plan, else at zero. ``gripper`` (a :class:`GripperShape` or the planner's
    ``Gripper``; default Justina's) draws the grasps. ``T_base_camera`` places
    camera-frame data; ``camera_target``/``camera_eye`` (m, base frame) override the
    default view."""
    if all(x is None for x in (robot, scene, cloud, plan, trajectory)):
        raise InvalidInput("nothing to show: give at least one of robot, scene, cloud, plan, "
                           "trajectory")
    view = SceneView()
    samples = None
    if robot is not None:
        check_robot(robot)
        if trajectory is not None:
            samples = sample_trajectory(trajectory, robot.nq, robot.joint_names, fps)
        if q is None and samples is not None:
            q = samples.q[0]
        if q is None and plan is not None and bool(getattr(plan, "success", False)) \
                and getattr(plan, "q", None) is not None:
            q = checks.vector(plan.q, "plan.q", robot.nq)
        view.add_robot(robot, q, geometry=geometry)
    elif trajectory is not None:
        raise InvalidInput("a trajectory needs a robot: pass robot=")
    elif q is not None:
        raise InvalidInput("q= needs a robot: pass robot=")
    if plan is not None:
        view.add_plan(plan, JUSTINA_SHAPE if gripper is None else gripper)
    if cloud is not None:
        view.add_cloud(cloud, T_base_camera, max_points)
    if scene is not None:
        view.add_scene(scene, cloud, T_base_camera)
    if trajectory is not None:
        view.add_trajectory(trajectory, fps)
    view.set_camera(camera_target, camera_eye)
    return view
