"""A MuJoCo clutter scene: Justina, the table, several catalogue objects (touching, stacked)
and a bin, with what the physics measures outside the planner.

:func:`build_clutter` compiles the robot and table as :func:`~optgrasp.sim.scene.build_scene`
does, with one free body per object and the bin as static boxes. :class:`WatchedArm` is a
:class:`~optgrasp.sim.driver.SimArm` that records every contact of the robot with anything
while the physics steps. World frame = the robot's base frame; metres, radians, kilograms.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import NDArray

from optgrasp.errors import InvalidInput
from optgrasp.grasp.place import PlaceRegion
from optgrasp.perception.synthetic import CATALOGUE, Table
from optgrasp.sim import scene as base
from optgrasp.sim.driver import SimArm

#: thickness (m) of the bin's floor and walls
BIN_WALL = 0.01
#: physics steps between two contact records of :class:`WatchedArm` (10 ms at 2 ms steps)
CONTACT_EVERY = 5


@dataclass(frozen=True)
class ClutterObject:
    """A catalogue object at (x, y) (m, base frame) with ``yaw`` (rad); ``on`` the index of
    the object it stands on (None: on the table)."""

    name: str
    x: float
    y: float
    yaw: float = 0.0
    on: int | None = None

    def __post_init__(self) -> None:
        if self.name not in CATALOGUE:
            raise InvalidInput(f"unknown catalogue object {self.name!r} "
                               f"(known: {sorted(CATALOGUE)})")
        for k in ("x", "y", "yaw"):
            if not math.isfinite(getattr(self, k)):
                raise InvalidInput(f"ClutterObject.{k} must be finite, got {getattr(self, k)!r}")

    @property
    def size(self) -> tuple[float, float, float]:
        return CATALOGUE[self.name].size


@dataclass(frozen=True, eq=False)
class ClutterScene:
    """A compiled clutter scene: the :class:`~optgrasp.sim.scene.SimScene` (its "object" is
    the first one), the objects, their bodies and free-joint addresses, the bin."""

    sim: base.SimScene
    objects: tuple[ClutterObject, ...]
    bodies: NDArray[np.int64]
    qpos: NDArray[np.int64]
    dofs: NDArray[np.int64]
    bin: PlaceRegion | None
    robot_bodies: frozenset[int] = field(default_factory=frozenset)
    arm_bodies: frozenset[int] = field(default_factory=frozenset)

    def poses(self) -> NDArray[np.float64]:
        """Poses (N, 4, 4) of the objects' centres in the base frame, as simulated now."""
        d = self.sim.data
        out = np.tile(np.eye(4), (len(self.bodies), 1, 1))
        out[:, :3, :3] = d.xmat[self.bodies].reshape(-1, 3, 3)
        out[:, :3, 3] = d.xpos[self.bodies]
        return out

    def start_poses(self) -> NDArray[np.float64]:
        """Where the objects stand at the start (N, 4, 4): on the table, or on the object
        named by ``on``, upright with their yaw."""
        h = self.sim.table.height
        out = []
        for o in self.objects:
            bottom = h
            if o.on is not None:
                below = out[o.on]
                bottom = below[2, 3] + 0.5 * self.objects[o.on].size[2]
            c, s = math.cos(o.yaw), math.sin(o.yaw)
            T = np.eye(4)
            T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
            T[:3, 3] = (o.x, o.y, bottom + 0.5 * o.size[2] + 1e-4)
            out.append(T)
        return np.array(out)

    def place_all(self) -> None:
        """Every object at its start pose, at rest (after :func:`~optgrasp.sim.scene.reset`,
        which keeps only the first object)."""
        d = self.sim.data
        for k, T in enumerate(self.start_poses()):
            a, yaw = self.qpos[k], self.objects[k].yaw
            d.qpos[a:a + 3] = T[:3, 3]
            d.qpos[a + 3:a + 7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
            d.qvel[self.dofs[k]:self.dofs[k] + 6] = 0.0
        mujoco.mj_forward(self.sim.model, d)

    def in_bin(self, poses: NDArray[np.float64] | None = None) -> NDArray[np.bool_]:
        """Which objects lie inside the bin (centre within its rectangle, below its rim), now
        or at ``poses`` (N, 4, 4, as :meth:`poses` returns them)."""
        if self.bin is None:
            return np.zeros(len(self.objects), bool)
        P = (self.poses() if poses is None else np.asarray(poses, float))[:, :3, 3]
        local = (P - np.asarray(self.bin.centre)) @ self.bin.frame[:3, :3]
        half = 0.5 * np.asarray(self.bin.size)
        return (np.all(np.abs(local[:, :2]) <= half, axis=1)
                & (local[:, 2] < self.bin.wall_height + 0.5 * max(o.size[2]
                                                                   for o in self.objects)))


def _check_objects(objects: Sequence[ClutterObject]) -> tuple[ClutterObject, ...]:
    objects = tuple(objects)
    if not objects:
        raise InvalidInput("a clutter scene needs at least one object")
    for k, o in enumerate(objects):
        if not isinstance(o, ClutterObject):
            raise InvalidInput(f"objects[{k}] must be a ClutterObject, got {type(o).__name__}")
        if o.on is not None and not (isinstance(o.on, int) and 0 <= o.on < k):
            raise InvalidInput(f"objects[{k}].on must name an earlier object (0..{k - 1}), "
                               f"got {o.on!r}")
    return objects


def _add_objects(world, objects: tuple[ClutterObject, ...], table: Table) -> None:
    for k, o in enumerate(objects):
        m, phys = CATALOGUE[o.name], base.PHYSICAL[o.name]
        body = world.add_body(name=f"object{k}", pos=[table.x_range[1] - 0.1 - 0.1 * k,
                                                      table.y_range[1] - 0.1,
                                                      table.height + 0.3 + 0.3 * k])
        body.add_freejoint(name=f"object{k}_free")
        if m.shape == "cylinder":
            kind, size = mujoco.mjtGeom.mjGEOM_CYLINDER, [m.size[0] / 2, m.size[2] / 2, 0]
        else:
            kind, size = mujoco.mjtGeom.mjGEOM_BOX, [s / 2 for s in m.size]
        body.add_geom(name=f"object{k}_geom", type=kind, size=size, mass=phys.mass, condim=4,
                      friction=[phys.friction, 0.01, 0.0001],
                      contype=base._OBJECT_TYPE, conaffinity=base._OBJECT_AFFINITY)


def _add_bin(world, region: PlaceRegion) -> None:
    """The bin: its floor and walls (:meth:`~optgrasp.grasp.place.PlaceRegion.walls`), static."""
    for i, box in enumerate(region.walls(BIN_WALL)):
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, box.frame[:3, :3].reshape(-1))
        world.add_geom(name=f"bin{i}", type=mujoco.mjtGeom.mjGEOM_BOX,
                       size=(0.5 * box.extents).tolist(), pos=box.frame[:3, 3].tolist(),
                       quat=quat.tolist(), contype=base._WORLD_TYPE,
                       conaffinity=base._WORLD_AFFINITY)


def build_clutter(robot, objects: Sequence[ClutterObject], table: Table = base.DEFAULT_TABLE,
                  bin_region: PlaceRegion | None = None,
                  gains: base.ServoGains | None = None,
                  timestep: float = base.TIMESTEP) -> ClutterScene:
    """Compile Justina, ``table``, ``objects`` (free bodies, put at their start poses by
    :meth:`ClutterScene.place_all`) and a ``bin_region`` bin ("bin" kind: a floor and walls)
    into one MuJoCo scene."""
    objects = _check_objects(objects)
    if not (math.isfinite(timestep) and 0.0 < timestep <= 0.01):
        raise InvalidInput(f"timestep must be in (0, 0.01] s, got {timestep!r}")
    spec = base._urdf_spec(robot)
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = base.IMPRATIO
    for g in spec.geoms:
        g.contype, g.conaffinity = base._ROBOT_TYPE, base._ROBOT_AFFINITY
    robot_names = {b.name for b in spec.bodies if b.name != "world"}
    for name in base.HEAD_BODIES:
        for g in spec.body(name).geoms:
            g.group = base.HEAD_GROUP
    spec.body(f"{robot.arm or 'right'}_tool").add_site(name=base.TOOL_SITE,
                                                        size=[0.005, 0.005, 0.005])
    base._add_table(spec.worldbody, table)
    _add_objects(spec.worldbody, objects, table)
    if bin_region is not None:
        _add_bin(spec.worldbody, bin_region)
    base._add_servos(spec, robot, gains or base.ServoGains())
    model = spec.compile()
    data = mujoco.MjData(model)
    return _wrap(robot, model, data, objects, table, bin_region, robot_names)


def _wrap(robot, model, data, objects, table, bin_region, robot_names) -> ClutterScene:
    def jnt(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)

    def act(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)

    arm = tuple(robot.joint_names)
    free = [jnt(f"object{k}_free") for k in range(len(objects))]
    bodies = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"object{k}")
                       for k in range(len(objects))])
    sim = base.SimScene(
        model=model, data=data, arm_joints=arm,
        arm_qpos=np.array([model.jnt_qposadr[jnt(n)] for n in arm]),
        arm_dof=np.array([model.jnt_dofadr[jnt(n)] for n in arm]),
        arm_act=np.array([act(n) for n in arm]),
        finger_qpos=np.array([model.jnt_qposadr[jnt(n)] for n in base.FINGER_JOINTS]),
        finger_act=np.array([act(n) for n in base.FINGER_JOINTS]),
        object_name=objects[0].name, object_qpos=int(model.jnt_qposadr[free[0]]),
        object_body=int(bodies[0]), object_size=tuple(objects[0].size), table=table,
        tool_site=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, base.TOOL_SITE))
    robot_ids = frozenset(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n)
                          for n in robot_names)
    arm_ids = _moved_by(model, int(model.jnt_bodyid[jnt(arm[0])]))
    scene = ClutterScene(sim, objects, bodies, np.array([model.jnt_qposadr[f] for f in free]),
                         np.array([model.jnt_dofadr[f] for f in free]), bin_region, robot_ids,
                         arm_ids)
    scene.place_all()
    return scene


def _moved_by(model, body: int) -> frozenset[int]:
    """``body`` and every body below it in the kinematic tree."""
    out = {body}
    for b in range(body + 1, model.nbody):
        if int(model.body_parentid[b]) in out:
            out.add(b)
    return frozenset(out)


class WatchedArm(SimArm):
    """A :class:`SimArm` that records, every :data:`CONTACT_EVERY` physics steps, which
    bodies the arm (the links its joints move, fingers included) touches: ``touched[round]``
    is the set of body ids (0 = the world: table, floor, bin) touched while ``round`` was
    set; ``rise[round]`` (N,) how far (m) each object's centre rose at most above where it
    stood when that round's first record was taken (the object taken rises by the lift,
    even when it is put back where it stood)."""

    def __init__(self, clutter: ClutterScene, **options) -> None:
        super().__init__(clutter.sim, **options)
        self.clutter = clutter
        self.round = 0
        self.touched: dict[int, set[int]] = {}
        self._robot = np.zeros(clutter.sim.model.nbody, bool)
        self._robot[list(clutter.arm_bodies)] = True
        self._robot_any = np.zeros(clutter.sim.model.nbody, bool)
        self._robot_any[list(clutter.robot_bodies)] = True
        self.rise: dict[int, np.ndarray] = {}
        self._z0: tuple[int, np.ndarray] | None = None

    def _advance(self, steps: int) -> None:
        m, d = self.sim.model, self.sim.data
        done = 0
        while done < steps:
            n = min(CONTACT_EVERY, steps - done)
            super()._advance(n)
            done += n
            self._record(m, d)

    def _record(self, m, d) -> None:
        z = d.xpos[self.clutter.bodies, 2]
        if self._z0 is None or self._z0[0] != self.round:
            self._z0 = (self.round, z.copy())
        peak = self.rise.setdefault(self.round, np.zeros(z.size))
        np.maximum(peak, z - self._z0[1], out=peak)
        if d.ncon == 0:
            return
        b1 = m.geom_bodyid[d.contact.geom1[:d.ncon]]
        b2 = m.geom_bodyid[d.contact.geom2[:d.ncon]]
        r1, r2 = self._robot[b1], self._robot[b2]
        body = self._robot_any
        other = np.concatenate([b2[r1 & ~body[b2]], b1[r2 & ~body[b1]]])
        if other.size:
            self.touched.setdefault(self.round, set()).update(int(b) for b in other)
