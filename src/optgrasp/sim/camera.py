"""The simulated Kinect on Justina's head: an organized depth image by ray casting.

One ray per pixel from the optical centre of the ``camera_optical`` body
(``mujoco.mj_multiRay``), so the depth comes from the physics scene as it is
(the arm included), not from the perception module's own renderer. The Kinect
noise of the synthetic scenes (:class:`~optgrasp.perception.synthetic.DepthNoise`)
is applied to it, and the cloud is returned in the camera's optical frame
(z forward, x right, y down), metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from optgrasp.errors import InvalidInput
from optgrasp.perception.cloud import KINECT, Intrinsics, PointCloud
from optgrasp.perception.synthetic import (
    LABEL_BACKGROUND,
    LABEL_INVALID,
    LABEL_TABLE,
    DepthNoise,
    apply_noise,
    object_label,
)
from optgrasp.sim.scene import HEAD_GROUP, SimScene

CAMERA_BODY = "camera_optical"
HEAD_JOINTS = ("head_pan", "head_tilt")
#: beyond this range (m) the Kinect returns nothing
MAX_RANGE = 4.0
#: head tilt (rad) of the synthetic scenes' default view of the table
DEFAULT_TILT = 0.85
#: depth noise of a :class:`Kinect` unless told otherwise (frozen, so shared safely)
DEFAULT_NOISE = DepthNoise()


@dataclass(frozen=True, eq=False)
class Capture:
    """One simulated frame: ``cloud`` in the camera frame, the camera's pose ``T_base_camera``
    (4x4, base frame) and per-pixel ``labels`` as in the synthetic scenes (0 invalid,
    1 table, 10 floor or robot, 20 the object)."""

    cloud: PointCloud
    T_base_camera: NDArray[np.float64]
    labels: NDArray[np.int32]


class Kinect:
    """Ray caster for one scene: the pixel rays are built once, reused every frame."""

    def __init__(self, sim: SimScene, intrinsics: Intrinsics = KINECT,
                 noise: DepthNoise | None = DEFAULT_NOISE):
        if noise is not None and not isinstance(noise, DepthNoise):
            raise InvalidInput(f"noise must be a DepthNoise or None, got {type(noise).__name__}")
        self.sim, self.intrinsics, self.noise = sim, intrinsics, noise
        m = sim.model
        self.body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, CAMERA_BODY)
        if self.body < 0:
            raise InvalidInput(f"the scene has no {CAMERA_BODY!r} body")
        self.head_qpos = np.array([m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)]
                                   for n in HEAD_JOINTS])
        self.head_act = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n)
                                  for n in HEAD_JOINTS])
        self.head_range = m.jnt_range[[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)
                                       for n in HEAD_JOINTS]]
        H, W = intrinsics.height, intrinsics.width
        u = (np.arange(W) - intrinsics.cx) / intrinsics.fx
        v = (np.arange(H) - intrinsics.cy) / intrinsics.fy
        self.rays = np.stack(np.broadcast_arrays(u[None, :], v[:, None], np.ones((H, W))),
                             axis=-1).reshape(-1, 3)
        self._groups = np.ones(6, dtype=np.uint8)
        self._groups[HEAD_GROUP] = 0
        self._geom = np.empty(H * W, dtype=np.int32)
        self._dist = np.empty(H * W, dtype=np.float64)
        obj_geoms = np.flatnonzero(m.geom_bodyid == sim.object_body)
        table = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "table")
        self._label_of = np.full(m.ngeom + 1, LABEL_BACKGROUND, dtype=np.int32)
        self._label_of[-1] = LABEL_INVALID  # geom id -1: no hit
        self._label_of[table] = LABEL_TABLE
        self._label_of[obj_geoms] = object_label(0)

    def look(self, pan: float, tilt: float) -> None:
        """Turn the head to ``pan``, ``tilt`` (rad; positive tilt looks down) and hold it."""
        lo, hi = self.head_range[:, 0], self.head_range[:, 1]
        q = np.array([pan, tilt], dtype=float)
        if not np.all(np.isfinite(q)) or np.any(q < lo) or np.any(q > hi):
            raise InvalidInput(f"head angles pan={pan!r}, tilt={tilt!r} outside the limits "
                               f"pan [{lo[0]}, {hi[0]}], tilt [{lo[1]}, {hi[1]}]")
        d = self.sim.data
        d.qpos[self.head_qpos] = q
        d.ctrl[self.head_act] = q
        mujoco.mj_forward(self.sim.model, d)

    def pose(self) -> NDArray[np.float64]:
        """Pose (4x4) of the optical frame in the base frame, as the scene is now."""
        T = np.eye(4)
        T[:3, :3] = self.sim.data.xmat[self.body].reshape(3, 3)
        T[:3, 3] = self.sim.data.xpos[self.body]
        return T

    def capture(self, rng: np.random.Generator | int | None = 0) -> Capture:
        """Cast the 640x480 rays from the camera as it stands and return the noisy cloud
        (camera frame) with its pose and labels."""
        m, d = self.sim.model, self.sim.data
        mujoco.mj_kinematics(m, d)
        T = self.pose()
        vec = self.rays @ T[:3, :3].T
        mujoco.mj_multiRay(m, d, T[:3, 3].copy(), vec.reshape(-1), self._groups, 1, self.body,
                           self._geom, self._dist, None, vec.shape[0], MAX_RANGE)
        H, W = self.intrinsics.height, self.intrinsics.width
        # the rays have unit z in the camera frame, so the distance along each is its depth
        hit = self._geom >= 0
        z = np.where(hit, self._dist, np.inf).reshape(H, W)
        if self.noise is not None:
            z = apply_noise(z, self.noise, self.intrinsics.fx, np.random.default_rng(rng))
        z = np.where(np.isfinite(z), z, np.nan)
        labels = self._label_of[np.where(hit, self._geom, -1)].reshape(H, W)
        labels[np.isnan(z)] = LABEL_INVALID
        pts = (self.rays.reshape(H, W, 3) * z[..., None]).astype(np.float32)
        return Capture(PointCloud(points=pts, frame="camera", labels=labels), T, labels)
