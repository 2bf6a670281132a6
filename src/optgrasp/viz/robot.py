"""The robot in the viewer: the URDF's visual (or collision) geometry, one node per moving body.

Geometry comes from pinocchio's geometry model
(``pin.buildGeomFromUrdf(model, urdf, pin.GeometryType.VISUAL)``) of the whole
robot: boxes, cylinders, spheres and capsules (as cylinders) are drawn as
primitives, STL/OBJ/Collada meshes from their files (inlined: a URDF with big
visual meshes makes a big page; ``geometry="collision"`` is often lighter);
anything else is listed in ``RobotView.skipped``. The scene tree is
``<root>/<joint>`` (pose of the joint frame in the robot's base frame) with one
child per geometry at its fixed placement, so an animation moves only the
joint nodes. Joints off the arm stay at zero unless ``locked`` gives them a
value (rad or m).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from optgrasp.errors import InvalidInput, ModelError, UnknownFrame
from optgrasp.viz import shapes

#: Largest disagreement (m) tolerated between the drawn tool and ``robot.fk``.
FK_TOLERANCE = 1e-6


def _node_name(name: str) -> str:
    return name.replace("/", "_") or "root"


class RobotView:
    """Draws ``robot`` (a :class:`~optgrasp.robot.Robot`) and poses its bodies for arm
    configurations ``q`` (rad); every pose is in the robot's base frame."""

    def __init__(self, robot: Any, locked: Mapping[str, float] | None = None,
                 geometry: str = "visual"):
        self.robot = robot
        self.model: pin.Model = robot.full_model
        self.data = self.model.createData()
        self.geom = load_geometry(self.model, Path(robot.urdf), geometry)
        self.q_ref = pin.neutral(self.model)
        for name, value in (locked or {}).items():
            if not self.model.existJointName(name):
                raise UnknownFrame(f"locked joint {name!r} does not exist in {self.model.name}")
            self.q_ref[self.model.joints[self.model.getJointId(name)].idx_q] = float(value)
        self.arm_ids = [self.model.getJointId(n) for n in robot.joint_names]
        self.q_index = np.array([self.model.joints[j].idx_q for j in self.arm_ids])
        self.base_id = self.model.getFrameId(robot.base_frame)
        self.tip_id = self.model.getFrameId(robot.tip_frame)
        self.skipped: list[str] = []
        self._shapes: list[tuple[int, str, Any, NDArray[np.float64]]] = []
        for g in self.geom.geometryObjects:
            drawn = self._shape(g)
            if drawn is None:
                self.skipped.append(g.name)
            else:
                self._shapes.append((g.parentJoint, _node_name(g.name), *drawn))
        self.body_ids = sorted({j for j, *_ in self._shapes})
        moving = set(self.arm_ids)
        #: joints carrying geometry that move with the arm
        self.moving_ids = [j for j in self.body_ids if moving & set(self.model.supports[j])]

    @staticmethod
    def _shape(g: pin.GeometryObject) -> tuple[Any, NDArray[np.float64]] | None:
        rgba = np.asarray(g.meshColor, dtype=float)
        rgb, opacity = rgba[:3], float(rgba[3]) if rgba.size > 3 else 1.0
        placement = g.placement.homogeneous
        G = g.geometry
        if isinstance(G, coal.Box):
            return shapes.box(2 * np.asarray(G.halfSide), rgb, opacity), placement
        if isinstance(G, (coal.Cylinder, coal.Capsule)):
            mesh, fix = shapes.cylinder(G.radius, 2 * G.halfLength, rgb, opacity)
            return mesh, placement @ fix
        if isinstance(G, coal.Sphere):
            d = 2 * G.radius
            return shapes.box([d, d, d], rgb, opacity), placement
        mesh = Path(g.meshPath) if g.meshPath else None
        if mesh is not None and mesh.suffix.lower() in shapes.MESH_FORMATS and mesh.is_file():
            scale = np.diag(np.append(np.asarray(g.meshScale, dtype=float), 1.0))
            return shapes.mesh_file(mesh, rgb, opacity), placement @ scale
        return None

    @property
    def joint_names(self) -> list[str]:
        """Names of the scene nodes, one per joint that carries geometry."""
        return [_node_name(self.model.names[j]) for j in self.body_ids]

    def full_q(self, q: ArrayLike) -> NDArray[np.float64]:
        """The whole robot's configuration with the arm at ``q``."""
        qf = self.q_ref.copy()
        qf[self.q_index] = self.robot.check_q(q)
        return qf

    def poses(self, q: ArrayLike) -> dict[str, NDArray[np.float64]]:
        """Pose (4x4, base frame) of every geometry-carrying joint at arm configuration ``q``."""
        pin.framesForwardKinematics(self.model, self.data, self.full_q(q))
        base_T_world = np.linalg.inv(self.data.oMf[self.base_id].homogeneous)
        return {_node_name(self.model.names[j]): base_T_world @ self.data.oMi[j].homogeneous
                for j in self.body_ids}

    def check_consistent(self, q: ArrayLike) -> None:
        """Raise when the drawn tool pose differs from ``robot.fk(q)`` (locked joints differ)."""
        pin.framesForwardKinematics(self.model, self.data, self.full_q(q))
        drawn = np.linalg.inv(self.data.oMf[self.base_id].homogeneous) @ \
            self.data.oMf[self.tip_id].homogeneous
        err = float(np.abs(drawn - self.robot.fk(q)).max())
        if err > FK_TOLERANCE:
            raise InvalidInput(f"the drawn tool pose differs from robot.fk(q) by {err:.3g}; "
                               "pass the robot's locked joint values as locked=")

    def draw(self, vis: Any, q: ArrayLike) -> None:
        """Add the robot under ``vis`` (a meshcat visualizer path) at configuration ``q``."""
        self.check_consistent(q)
        for jid, name, mesh, placement in self._shapes:
            node = vis[_node_name(self.model.names[jid])][name]
            node.set_object(mesh)
            node.set_transform(placement)
        self.set_pose(vis, q)

    def set_pose(self, vis: Any, q: ArrayLike) -> None:
        """Move the drawn robot to ``q``."""
        for name, T in self.poses(q).items():
            vis[name].set_transform(T)

    def tool_pose(self, q: ArrayLike) -> NDArray[np.float64]:
        """Tool pose (4x4, base frame), as ``robot.fk``."""
        return self.robot.fk(q)

    def key_points(self, q: ArrayLike) -> NDArray[np.float64]:
        """Origins (N, 3) of the bodies that move (the arm) or are not on the root
        (the head) at ``q``, for framing the camera on the arm rather than the base."""
        names = {_node_name(self.model.names[j]) for j in self.body_ids if j != 0}
        return np.array([T[:3, 3] for n, T in self.poses(q).items() if n in names])


GEOMETRY_TYPES = {"visual": pin.GeometryType.VISUAL, "collision": pin.GeometryType.COLLISION}


def load_geometry(model: pin.Model, urdf: Path, geometry: str = "visual") -> pin.GeometryModel:
    """The URDF's ``geometry`` ("visual" or "collision") model; ``package://`` mesh paths
    are looked up in the folders above the URDF."""
    if geometry not in GEOMETRY_TYPES:
        raise InvalidInput(f"geometry must be one of {sorted(GEOMETRY_TYPES)}, got {geometry!r}")
    package_dirs = [str(p) for p in list(urdf.resolve().parents)[:6]]
    try:
        return pin.buildGeomFromUrdf(model, str(urdf), GEOMETRY_TYPES[geometry],
                                     package_dirs=package_dirs)
    except (ValueError, RuntimeError) as exc:
        raise ModelError(f"cannot load the {geometry} geometry of {str(urdf)!r}: {exc}") from exc


def check_robot(robot: Any) -> None:
    """Raise unless ``robot`` looks like an :class:`~optgrasp.robot.Robot`."""
    missing = [a for a in ("full_model", "urdf", "joint_names", "base_frame", "tip_frame",
                           "fk", "check_q", "nq") if not hasattr(robot, a)]
    if missing:
        raise InvalidInput(f"robot must be an optgrasp Robot (load_robot()), got "
                           f"{type(robot).__name__} without {missing}")
