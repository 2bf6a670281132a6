"""A MuJoCo scene of the pick experiment: Justina from its URDF, a table, one object.

The robot is compiled from ``models/justina.urdf`` (primitive collision geometry,
visuals discarded, every link kept as a body so the tool frame exists). World
frame = the robot's base frame (z up). Every hinge joint gets a position
actuator whose gain follows its servo's stall torque and whose force is clamped
to it (the URDF's ``effort``), like a Dynamixel in position mode. The table and
the object are added with :class:`mujoco.MjSpec`; the object is a free body
that :func:`place_object` puts on the table top. Metres, radians, kilograms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgrasp.errors import InvalidInput
from optgrasp.perception.synthetic import CATALOGUE, Table

FINGER_JOINTS = ("right_finger_a_joint", "right_finger_b_joint")
TOOL_SITE = "right_tool_site"
OBJECT_BODY = "object"
TIMESTEP = 0.002
#: ratio of the friction constraints' impedance to the normal ones' (MuJoCo ``impratio``,
#: elliptic cones). At MuJoCo's default of 1 the soft friction lets a contact creep well
#: inside its friction cone: a box pushed sideways with half the force that would slide
#: it moves 1.3 mm in 1 s, and a cereal box gripped 33 mm from its centre of mass, with
#: about twice the friction torque its weight needs, turns 43 deg in the fingers during
#: the lift. Dry friction holds still below its limit; 10 cuts that creep about fivefold
#: and leaves the slide limit itself (the friction coefficients) unchanged.
IMPRATIO = 10.0
#: the head's own links sit around the camera; their geoms go in a group the camera skips
HEAD_BODIES = ("head_pan_link", "head_tilt_link", "camera_optical")
HEAD_GROUP = 3
#: the table :func:`build_scene` uses unless given one (the default ``Table``, 0.75 m high)
DEFAULT_TABLE = Table()

# contact groups: the robot touches the world, never itself
_ROBOT_TYPE, _ROBOT_AFFINITY = 2, 0
_WORLD_TYPE, _WORLD_AFFINITY = 1, 2
_OBJECT_TYPE, _OBJECT_AFFINITY = 1, 3


@dataclass(frozen=True)
class Physical:
    """Mass (kg) and sliding friction of a catalogue object (all ASSUMED: the thesis
    weighs nothing; cardboard and plastic on plastic fingers)."""

    mass: float
    friction: float


#: Masses and friction of the thesis' seven objects (ASSUMED; sizes from ``CATALOGUE``).
PHYSICAL: dict[str, Physical] = {
    "cereal box": Physical(0.40, 0.8),
    "juice box": Physical(0.25, 0.8),
    "milk drink": Physical(0.20, 0.8),
    "game controller": Physical(0.20, 0.9),
    "chocolate bar": Physical(0.10, 0.8),
    "book": Physical(0.35, 0.8),
    "paper bag": Physical(0.15, 0.7),
}


@dataclass(frozen=True)
class ServoGains:
    """Position-servo model: gain ``kp_per_nm`` (1/rad) times the joint's stall torque
    gives the stiffness (N.m/rad); damping ``kv_ratio`` * stiffness (N.m.s/rad);
    ``armature`` (kg.m^2) is the rotor inertia seen through the 1:200 gearbox;
    the fingers are driven with at most ``finger_torque`` (N.m, a lowered torque
    limit) so that a closed gripper squeezes instead of crushing. ASSUMED values."""

    kp_per_nm: float = 100.0
    kv_ratio: float = 0.04
    armature: float = 0.02
    finger_kp: float = 10.0
    finger_torque: float = 0.8


@dataclass(frozen=True, eq=False)
class SimScene:
    """A compiled scene and its state: ``model``/``data`` (MuJoCo), the arm joints'
    qpos addresses and actuator ids in the robot's joint order, the fingers', and
    the object's free joint and size."""

    model: mujoco.MjModel
    data: mujoco.MjData
    arm_joints: tuple[str, ...]
    arm_qpos: NDArray[np.int64]
    arm_dof: NDArray[np.int64]
    arm_act: NDArray[np.int64]
    finger_qpos: NDArray[np.int64]
    finger_act: NDArray[np.int64]
    object_name: str
    object_qpos: int
    object_body: int
    object_size: tuple[float, float, float]
    table: Table
    tool_site: int

    def set_arm(self, q: ArrayLike) -> None:
        """Put the arm at ``q`` (rad), at rest, with the actuators holding it there."""
        q = np.asarray(q, dtype=float)
        self.data.qpos[self.arm_qpos] = q
        self.data.qvel[self.arm_dof] = 0.0
        self.data.ctrl[self.arm_act] = q
        mujoco.mj_forward(self.model, self.data)

    def arm_q(self) -> NDArray[np.float64]:
        """Measured arm joint positions (rad), robot joint order."""
        return self.data.qpos[self.arm_qpos].copy()

    def tool_pose(self) -> NDArray[np.float64]:
        """Pose (4x4) of the tool site in the base (world) frame."""
        T = np.eye(4)
        T[:3, :3] = self.data.site_xmat[self.tool_site].reshape(3, 3)
        T[:3, 3] = self.data.site_xpos[self.tool_site]
        return T

    def object_pose(self) -> NDArray[np.float64]:
        """Pose (4x4) of the object's centre in the base (world) frame."""
        T = np.eye(4)
        T[:3, :3] = self.data.xmat[self.object_body].reshape(3, 3)
        T[:3, 3] = self.data.xpos[self.object_body]
        return T


def finger_angle(width: float, pivot: float = 0.045, length: float = 0.09,
                 thickness: float = 0.012) -> float:
    """Finger joint angle (rad, positive closes) for a gap ``width`` (m) between the
    fingertips' inner faces, with the pivots ``pivot`` m either side of the tool axis and
    ``length`` m fingers ``thickness`` m thick."""
    s = (pivot - 0.5 * thickness - 0.5 * width) / length
    if not (math.isfinite(width) and -1.0 <= s <= 1.0):
        raise InvalidInput(f"gripper width {width!r} m is outside what fingers of {length} m "
                           f"pivoting at +/-{pivot} m can reach")
    return math.asin(s)


def finger_width(angles, pivot: float = 0.045, length: float = 0.09,
                 thickness: float = 0.012) -> float:
    """The gap (m) between the fingertips' inner faces of fingers at joint ``angles`` (rad,
    positive closes; one per finger), the inverse of :func:`finger_angle`: each fingertip
    stands ``pivot - thickness / 2 - length * sin(angle)`` m off the tool axis."""
    return float(sum(pivot - 0.5 * thickness - length * math.sin(float(a)) for a in angles))


def _urdf_spec(robot) -> mujoco.MjSpec:
    text = robot.urdf.read_text()
    tag = "<robot name="
    at = text.find(tag)
    if at < 0:
        raise InvalidInput(f"{robot.urdf} has no <robot> element")
    end = text.index(">", at) + 1
    ext = ('<mujoco><compiler discardvisual="true" fusestatic="false" '
           'balanceinertia="true" strippath="true"/></mujoco>')
    return mujoco.MjSpec.from_string(text[:end] + ext + text[end:])


def build_scene(robot, object_name: str, table: Table = DEFAULT_TABLE,
                gains: ServoGains = ServoGains(), timestep: float = TIMESTEP) -> SimScene:
    """Compile Justina (``robot`` from :func:`optgrasp.robot.load_robot`), ``table`` and
    the catalogue object ``object_name`` into one MuJoCo scene; the object starts at
    the table's far corner until :func:`place_object` moves it."""
    if object_name not in CATALOGUE:
        raise InvalidInput(f"unknown catalogue object {object_name!r} (known: {sorted(CATALOGUE)})")
    if not (math.isfinite(timestep) and 0.0 < timestep <= 0.01):
        raise InvalidInput(f"timestep must be in (0, 0.01] s, got {timestep!r}")
    spec = _urdf_spec(robot)
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = IMPRATIO
    for g in spec.geoms:
        g.contype, g.conaffinity = _ROBOT_TYPE, _ROBOT_AFFINITY
    for name in HEAD_BODIES:
        for g in spec.body(name).geoms:
            g.group = HEAD_GROUP
    tool = spec.body(f"{robot.arm or 'right'}_tool")
    tool.add_site(name=TOOL_SITE, size=[0.005, 0.005, 0.005])

    _add_table(spec.worldbody, table)
    _add_object(spec.worldbody, table, object_name)
    _add_servos(spec, robot, gains)

    model = spec.compile()
    data = mujoco.MjData(model)

    def jnt(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)

    def act_id(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)

    arm = tuple(robot.joint_names)
    free = jnt("object_free")
    sim = SimScene(
        model=model, data=data, arm_joints=arm,
        arm_qpos=np.array([model.jnt_qposadr[jnt(n)] for n in arm]),
        arm_dof=np.array([model.jnt_dofadr[jnt(n)] for n in arm]),
        arm_act=np.array([act_id(n) for n in arm]),
        finger_qpos=np.array([model.jnt_qposadr[jnt(n)] for n in FINGER_JOINTS]),
        finger_act=np.array([act_id(n) for n in FINGER_JOINTS]),
        object_name=object_name, object_qpos=int(model.jnt_qposadr[free]),
        object_body=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY),
        object_size=tuple(CATALOGUE[object_name].size), table=table,
        tool_site=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, TOOL_SITE),
    )
    mujoco.mj_forward(model, data)
    return sim


def _add_table(world, table: Table) -> None:
    """The floor and the table top (a 4 cm slab whose top is at ``table.height``)."""
    world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1],
                   contype=_WORLD_TYPE, conaffinity=_WORLD_AFFINITY)
    thick = 0.04
    (x0, x1), (y0, y1) = table.x_range, table.y_range
    world.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX,
                   size=[(x1 - x0) / 2, (y1 - y0) / 2, thick / 2],
                   pos=[(x0 + x1) / 2, (y0 + y1) / 2, table.height - thick / 2],
                   contype=_WORLD_TYPE, conaffinity=_WORLD_AFFINITY, friction=[0.6, 0.005, 0.0001])


def _add_object(world, table: Table, object_name: str) -> None:
    """The catalogue object on a free joint, at the table's far corner."""
    m, phys = CATALOGUE[object_name], PHYSICAL[object_name]
    x1, y1 = table.x_range[1], table.y_range[1]
    body = world.add_body(name=OBJECT_BODY, pos=[x1 - 0.2, y1 - 0.2, table.height + m.size[2] / 2])
    body.add_freejoint(name="object_free")
    if m.shape == "cylinder":
        kind, size = mujoco.mjtGeom.mjGEOM_CYLINDER, [m.size[0] / 2, m.size[2] / 2, 0]
    else:
        kind, size = mujoco.mjtGeom.mjGEOM_BOX, [s / 2 for s in m.size]
    body.add_geom(name="object_geom", type=kind, size=size, mass=phys.mass, condim=4,
                  friction=[phys.friction, 0.01, 0.0001],
                  contype=_OBJECT_TYPE, conaffinity=_OBJECT_AFFINITY)


def _add_servos(spec, robot, gains: ServoGains) -> None:
    """A position servo on every hinge: the arm's at their stall torques, the fingers' at
    ``gains.finger_torque``."""
    fingers = set(FINGER_JOINTS)
    for j in spec.joints:
        if j.type != mujoco.mjtJoint.mjJNT_HINGE:
            continue
        jid = robot.full_model.getJointId(j.name)
        effort = float(robot.full_model.effortLimit[robot.full_model.joints[jid].idx_v])
        if j.name in fingers:
            kp, fmax = gains.finger_kp, min(gains.finger_torque, effort)
        else:
            kp, fmax = gains.kp_per_nm * effort, effort
        j.armature = gains.armature
        act = spec.add_actuator(name=j.name, target=j.name,
                                trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=kp, kv=gains.kv_ratio * kp)
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-fmax, fmax]


def place_object(sim: SimScene, x: float, y: float, yaw: float) -> None:
    """Stand the object upright at (x, y) (m, base frame) with ``yaw`` (rad) about z on
    the table top, at rest."""
    for name, v in (("x", x), ("y", y), ("yaw", yaw)):
        if not math.isfinite(v):
            raise InvalidInput(f"object {name} must be finite, got {v!r}")
    (x0, x1), (y0, y1) = sim.table.x_range, sim.table.y_range
    if not (x0 <= x <= x1 and y0 <= y <= y1):
        raise InvalidInput(f"object position ({x}, {y}) is off the table "
                           f"x {sim.table.x_range}, y {sim.table.y_range}")
    a = sim.object_qpos
    sim.data.qpos[a:a + 3] = (x, y, sim.table.height + sim.object_size[2] / 2)
    sim.data.qpos[a + 3:a + 7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
    dof = sim.model.jnt_dofadr[sim.model.body_jntadr[sim.object_body]]
    sim.data.qvel[dof:dof + 6] = 0.0
    mujoco.mj_forward(sim.model, sim.data)


def reset(sim: SimScene, q_arm: ArrayLike, open_width: float = 0.10) -> None:
    """Every joint at zero and at rest, then the arm at ``q_arm`` (rad) and the gripper
    open to ``open_width`` (m); the object stays where it is."""
    d = sim.data
    obj = d.qpos[sim.object_qpos:sim.object_qpos + 7].copy()
    mujoco.mj_resetData(sim.model, d)
    d.qpos[sim.object_qpos:sim.object_qpos + 7] = obj
    a = finger_angle(open_width)
    d.qpos[sim.finger_qpos] = a
    d.ctrl[sim.finger_act] = a
    sim.set_arm(q_arm)
