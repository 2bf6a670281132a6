"""Grasp problems as TOML files: a scene, which object, the gripper, cost weights, solver settings.

::

    description = "cereal box standing in front of the arm"
    q_current = [0, 0, 0, 0, 0, 0, 0]          # optional, rad

    [scene]
    kind = "synthetic"                           # or "cloud"
    objects = [{ name = "cereal box", x = 0.38, y = -0.22, yaw = 0.3 }]
    # each object: a catalogue name, or shape = "box" | "cylinder" with size = [l, w, h]
    head = { pan = 0.0, tilt = 0.85 }            # or camera_pose = 16 numbers (row-major)
    noise = true
    seed = 0
    # kind = "cloud": path = "scene.pcd" (relative to this file), with head or camera_pose

    [object]
    select = "nearest"                           # "nearest" (to the robot), "largest", "index"
    index = 0                                    # with select = "index"

    [gripper]                                    # any Gripper field (m)
    [weights]                                    # GraspWeights fields; joint_alpha, joint
    [solver]                                     # PlannerSettings fields (rad, m)

Every table and key is optional except ``[scene]``; unknown keys, wrong
types and impossible values raise :class:`ProblemError` naming the key and
the file. ``optgrasp plan`` is :func:`load_problem`, :func:`solve_problem` and
:func:`plan_report` (tuning over problems: :mod:`optgrasp.tuning`).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from optgrasp.errors import InvalidInput
from optgrasp.grasp.gripper import Gripper
from optgrasp.grasp.planner import plan_grasp
from optgrasp.grasp.results import GraspPlan
from optgrasp.grasp.settings import GraspWeights, PlannerSettings
from optgrasp.ik.cost import CostWeights
from optgrasp.perception import load_cloud, make_scene, perceive
from optgrasp.perception.cloud import check_pose
from optgrasp.perception.scene import SELECTIONS, rank_objects
from optgrasp.perception.synthetic import CATALOGUE, DepthNoise, SceneObject
from optgrasp.perception.table import robot_table_prior
from optgrasp.robot import load_robot

SELECT = (*SELECTIONS, "index")
_TOP = {"description", "q_current", "scene", "object", "gripper", "weights", "solver"}
_SCENE = {"kind", "objects", "head", "camera_pose", "noise", "seed", "path"}
_OBJ = {"name", "shape", "size", "x", "y", "yaw"}


class ProblemError(InvalidInput):
    """A problem file that cannot be used; the message names the file and the key."""


#: upper bounds of the numbers that size the planner's work, and of every weight: beyond
#: them a problem would run for hours or overflow the optimiser (inclusive)
MAX_INT = {"solver.cylinder_sectors": 72, "solver.starts_per_family": 64,
           "solver.max_iter": 10_000}
MAX_WEIGHT = 1e6
MAX_SEED = 2**63 - 1


@dataclass(frozen=True)
class Problem:
    """A loaded problem; ``scene`` keeps the raw ``[scene]`` table (checked)."""

    path: Path
    description: str
    scene: dict
    select: str
    index: int
    gripper: Gripper
    weights: GraspWeights
    settings: PlannerSettings
    q_current: tuple[float, ...] | None


def _err(path: Path, key: str, msg: str) -> ProblemError:
    return ProblemError(f"{path}: {key}: {msg}")


def _keys(path: Path, table: Any, allowed: set[str], where: str) -> dict:
    if not isinstance(table, dict):
        raise _err(path, where, f"must be a table, got {type(table).__name__}")
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise _err(path, f"{where}.{unknown[0]}" if where else unknown[0],
                   f"unknown key (known: {sorted(allowed)})")
    return table


def _number(path: Path, key: str, v: Any, lo: float | None = None) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise _err(path, key, f"must be a finite number, got {v!r}")
    if lo is not None and v < lo:
        raise _err(path, key, f"must be >= {lo}, got {v!r}")
    return float(v)


def _numbers(path: Path, key: str, v: Any, n: int | None = None) -> tuple[float, ...]:
    if not isinstance(v, list):
        raise _err(path, key, f"must be an array of numbers, got {type(v).__name__}")
    out = tuple(_number(path, f"{key}[{i}]", x) for i, x in enumerate(v))
    if n is not None and len(out) != n:
        raise _err(path, key, f"must have {n} numbers, got {len(out)}")
    return out


def _dataclass_from(path: Path, cls, table: Any, where: str):
    table = _keys(path, table, {f.name for f in fields(cls)}, where)
    values = {}
    for f in fields(cls):
        if f.name not in table:
            continue
        v = table[f.name]
        if f.name == "families":
            if isinstance(v, str):
                v = [v]
            if not (isinstance(v, list) and all(isinstance(x, str) for x in v)):
                raise _err(path, f"{where}.families", f"must be an array of names, got {v!r}")
            values[f.name] = tuple(v)
        elif isinstance(f.default, bool):
            if not isinstance(v, bool):
                raise _err(path, f"{where}.{f.name}", f"must be true or false, got {v!r}")
            values[f.name] = v
        elif isinstance(f.default, int):
            if isinstance(v, bool) or not isinstance(v, int):
                raise _err(path, f"{where}.{f.name}", f"must be an integer, got {v!r}")
            top = MAX_INT.get(f"{where}.{f.name}")
            if top is not None and not 1 <= v <= top:
                raise _err(path, f"{where}.{f.name}", f"must be in [1, {top}], got {v!r}")
            values[f.name] = v
        else:
            values[f.name] = _number(path, f"{where}.{f.name}", v)
            if where == "weights" and v > MAX_WEIGHT:
                raise _err(path, f"{where}.{f.name}", f"must be in [0, {MAX_WEIGHT:g}], got {v!r}")
    try:
        return cls(**values), table
    except InvalidInput as exc:
        raise _err(path, where, str(exc)) from exc


def _check_scene(path: Path, table: Any) -> dict:

    table = _keys(path, table, _SCENE, "scene")
    kind = table.get("kind", "synthetic")
    if kind not in ("synthetic", "cloud"):
        raise _err(path, "scene.kind", f"must be 'synthetic' or 'cloud', got {kind!r}")
    if "head" in table and "camera_pose" in table:
        raise _err(path, "scene.camera_pose", "give either head or camera_pose, not both")
    if "head" in table:
        head = _keys(path, table["head"], {"pan", "tilt"}, "scene.head")
        for k in ("pan", "tilt"):
            if k in head:
                _number(path, f"scene.head.{k}", head[k])
    if "camera_pose" in table:
        _numbers(path, "scene.camera_pose", table["camera_pose"], 16)
    if "seed" in table:
        seed = table["seed"]
        if isinstance(seed, bool) or not isinstance(seed, int):
            raise _err(path, "scene.seed", f"must be an integer, got {seed!r}")
        if not 0 <= seed <= MAX_SEED:
            raise _err(path, "scene.seed", f"must be in [0, 2**63 - 1], got {seed!r}")
    if "noise" in table and not isinstance(table["noise"], bool):
        raise _err(path, "scene.noise", f"must be true or false, got {table['noise']!r}")
    if kind == "cloud":
        if "path" not in table or not isinstance(table["path"], str):
            raise _err(path, "scene.path", "a cloud scene needs path = \"file.pcd\"")
        if "objects" in table:
            raise _err(path, "scene.objects", "a cloud scene takes its objects from the cloud")
        return table
    if "path" in table:
        raise _err(path, "scene.path", "only a cloud scene has a path")
    objs = table.get("objects")
    if not isinstance(objs, list) or not objs:
        raise _err(path, "scene.objects", "a synthetic scene needs a non-empty array of objects")
    for i, o in enumerate(objs):
        where = f"scene.objects[{i}]"
        o = _keys(path, o, _OBJ, where)
        for k in ("x", "y"):
            if k not in o:
                raise _err(path, f"{where}.{k}", "missing (object position in m, base frame)")
            _number(path, f"{where}.{k}", o[k])
        if "yaw" in o:
            _number(path, f"{where}.yaw", o["yaw"])
        if "size" in o:
            size = _numbers(path, f"{where}.size", o["size"], 3)
            if any(v <= 0 for v in size):
                raise _err(path, f"{where}.size", f"must be three positive lengths, got {size}")
        name = o.get("name")
        if name is not None and not isinstance(name, str):
            raise _err(path, f"{where}.name", f"must be a string, got {name!r}")
        if "size" not in o and name not in CATALOGUE:
            raise _err(path, f"{where}.name", f"{name!r} is not a catalogue object "
                       f"({sorted(CATALOGUE)}); give shape and size")
        if o.get("shape", "box") not in ("box", "cylinder"):
            raise _err(path, f"{where}.shape", f"must be 'box' or 'cylinder', got {o['shape']!r}")
    return table


def load_problem(path: str | Path) -> Problem:
    """Read and check the problem file ``path`` (see the module docstring)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_bytes().decode("utf-8"))
    except FileNotFoundError as exc:
        raise ProblemError(f"{path}: no such problem file") from exc
    except IsADirectoryError as exc:
        raise ProblemError(f"{path}: is a folder, not a problem file") from exc
    except OSError as exc:
        raise ProblemError(f"{path}: cannot be read: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise ProblemError(f"{path}: not UTF-8 text (byte {exc.start}: "
                           f"{exc.object[exc.start:exc.start + 1]!r})") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ProblemError(f"{path}: not valid TOML: {exc}") from exc
    _keys(path, data, _TOP, "")
    if "scene" not in data:
        raise _err(path, "scene", "missing (the [scene] table is required)")
    scene = _check_scene(path, data["scene"])
    desc = data.get("description", "")
    if not isinstance(desc, str):
        raise _err(path, "description", f"must be a string, got {desc!r}")
    obj = _keys(path, data.get("object", {}), {"select", "index"}, "object")
    select = obj.get("select", "nearest")
    if select not in SELECT:
        raise _err(path, "object.select", f"must be one of {SELECT}, got {select!r}")
    index = obj.get("index", 0)
    if isinstance(index, bool) or not isinstance(index, int) or index < 0:
        raise _err(path, "object.index", f"must be an integer >= 0, got {index!r}")
    gripper, _ = _dataclass_from(path, Gripper, data.get("gripper", {}), "gripper")
    wt = _keys(path, data.get("weights", {}),
               {f.name for f in fields(GraspWeights)} | {"joint_alpha"}, "weights")
    weights, _ = _dataclass_from(path, GraspWeights, {k: v for k, v in wt.items()
                                                      if k not in ("joint", "joint_alpha")},
                                 "weights")
    if "joint_alpha" in wt or "joint" in wt:
        alpha = _number(path, "weights.joint_alpha", wt.get("joint_alpha", 0.5), 0.0)
        if alpha > MAX_WEIGHT:
            raise _err(path, "weights.joint_alpha",
                       f"must be in [0, {MAX_WEIGHT:g}], got {alpha!r}")
        joint = _numbers(path, "weights.joint", wt["joint"], None) if "joint" in wt else None
        if joint is not None and not all(0 <= w <= MAX_WEIGHT for w in joint):
            raise _err(path, "weights.joint", f"each weight must be in [0, {MAX_WEIGHT:g}], "
                       f"got {list(joint)}")
        try:
            weights = replace(weights, joint=CostWeights(alpha=alpha, joint=joint))
        except InvalidInput as exc:
            raise _err(path, "weights.joint", str(exc)) from exc
    settings, _ = _dataclass_from(path, PlannerSettings, data.get("solver", {}), "solver")
    q = data.get("q_current")
    q_current = _numbers(path, "q_current", q) if q is not None else None
    return Problem(path, desc, scene, select, index, gripper, weights, settings, q_current)


def _camera_pose(problem: Problem, robot) -> np.ndarray:
    sc = problem.scene
    if "camera_pose" in sc:
        try:
            return check_pose(np.array(sc["camera_pose"], float).reshape(4, 4), "camera_pose")
        except InvalidInput as exc:
            raise _err(problem.path, "scene.camera_pose", str(exc)) from exc
    head = sc.get("head", {})
    try:
        return robot.camera_pose(float(head.get("pan", 0.0)), float(head.get("tilt", 0.85)))
    except InvalidInput as exc:
        raise _err(problem.path, "scene.head", str(exc)) from exc


def build_scene(problem: Problem, robot):
    """Render (or load) and perceive the problem's scene: ``(Scene, objects)`` in the base
    frame, ``objects`` ordered by the problem's selection (the chosen one first; the same
    ranking as :func:`~optgrasp.pipeline.select_object`)."""

    sc = problem.scene
    T = _camera_pose(problem, robot)
    if sc.get("kind", "synthetic") == "cloud":
        cloud = load_cloud(problem.path.parent / sc["path"], T_base_camera=T)
    else:
        objs = []
        for o in sc["objects"]:
            m = CATALOGUE.get(o.get("name", ""))
            shape = o.get("shape", m.shape if m else "box")
            size = tuple(o["size"]) if "size" in o else m.size
            objs.append(SceneObject(o.get("name", shape), shape, size, float(o["x"]),
                                    float(o["y"]), float(o.get("yaw", 0.0))))
        noise = DepthNoise() if sc.get("noise", True) else None
        cloud = make_scene(objs, camera_pose=T, noise=noise, rng=sc.get("seed", 0)).cloud
    scene = perceive(cloud, table_prior=robot_table_prior(robot))
    found = list(scene.objects)
    if not found:
        return scene, []
    if problem.select in SELECTIONS:
        found = [found[i] for i in rank_objects(found, problem.select, robot.arm_origin)]
    else:
        if problem.index >= len(found):
            raise _err(problem.path, "object.index",
                       f"{problem.index} but perception found {len(found)} object(s)")
        found.insert(0, found.pop(problem.index))
    return scene, found


def solve_problem(problem: Problem, robot=None) -> tuple[GraspPlan | None, Any, Any]:
    """Plan the problem: ``(plan or None when no object was found, scene, object)``."""

    robot = robot or load_robot()
    scene, objs = build_scene(problem, robot)
    if not objs:
        return None, scene, None
    plan = plan_grasp(robot, objs[0], scene, problem.weights, problem.gripper,
                      problem.q_current, settings=problem.settings)
    return plan, scene, objs[0]


def plan_report(problem: Problem, plan: GraspPlan | None, obj) -> Any:
    """A rich table of the plan (poses in the base frame, m and rad)."""
    from rich.markup import escape
    from rich.table import Table

    t = Table(title=escape(f"{problem.path.name}: {problem.description or 'grasp plan'}"))
    t.add_column("item", justify="left")
    t.add_column("value", justify="left")
    row = t.add_row

    def add(item: str, value: str) -> None:
        row(escape(item), escape(value))

    if plan is None:
        add("result", "no object found on the table")
        return t
    add("object", f"{obj.shape}, extents {np.round(obj.extents, 3).tolist()} m at "
                        f"{np.round(obj.box_centre, 3).tolist()}")
    add("result", f"{'grasp found' if plan.success else 'no feasible grasp'} "
                        f"({plan.time_s * 1e3:.1f} ms)")
    if plan.success:
        add("family", plan.label)
        add("cost", f"{plan.cost:.3f} = " + " + ".join(
            f"{k} {v:.3f}" for k, v in plan.cost_terms.items()))
        for name, q, T in (("grasp", plan.q, plan.grasp_pose),
                           ("pre-grasp", plan.q_pregrasp, plan.pregrasp_pose),
                           ("lift", plan.q_lift, plan.lift_pose)):
            add(f"{name} q (rad)", " ".join(f"{v:+.3f}" for v in q))
            add(f"{name} position (m)", " ".join(f"{v:.3f}" for v in T[:3, 3]))
        add("alternatives", ", ".join(f"{a.label} ({a.cost:.3f})"
                                            for a in plan.alternatives) or "none")
    for fam, why in plan.reasons.items():
        add(f"{fam}: no grasp", why)
    return t
