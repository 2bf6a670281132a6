"""One clutter trial in physics: clear a MuJoCo table of several objects into a bin.

:func:`~optgrasp.clear.clear_table` runs on a :class:`~optgrasp.sim.clutter.WatchedArm`
and sees the simulated head Kinect. Everything graded is measured in MuJoCo, outside the
planner: the objects that end in the bin, the picks that moved a neighbour more than
``moved`` m or toppled it (body poses before and after each round), the rounds in which
the arm touched anything but the object it took (MuJoCo contacts), times.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from optgrasp.clear import JUSTINA_BIN as BIN
from optgrasp.clear import clear_table
from optgrasp.collision.geometry import BoxObstacle
from optgrasp.errors import InvalidInput
from optgrasp.grasp.baselines import plan_thesis
from optgrasp.grasp.place import footprint_clearance
from optgrasp.motion.settings import MotionSettings
from optgrasp.perception.synthetic import CATALOGUE
from optgrasp.sim.camera import Kinect
from optgrasp.sim.clutter import ClutterObject, WatchedArm, build_clutter
from optgrasp.sim.scene import reset
from optgrasp.sim.trial import Q_REST

CLEAR_STRATEGIES = ("clutter", "blind", "thesis")
#: where the objects stand (x, y ranges, m, base frame): the front right of the table, no
#: deeper than the arm reaches into it (beyond x = 0.48 m its grasps of the catalogue
#: objects, alone on the table, fail one time in three and more; the robot would step closer)
CLUTTER_REGION = ((0.30, 0.48), (-0.52, 0.02))
FLAT = ("book", "game controller", "chocolate bar")
ON_TOP = ("milk drink", "juice box")
#: head angles (pan, tilt; rad) looking down at the clutter region, both with the floor in
#: view beyond the table's edges, the second more of it; of the 132 footprints of the first
#: 30 scenes, 128 and 123 are wholly inside the image (at (-0.6, 0.7), looking over the
#: region, only 57 were, and cut objects are perceived cut)
HEAD_TABLE, HEAD_FLOOR = (-0.45, 0.95), (-0.6, 0.95)


@dataclass(frozen=True)
class ClutterSpec:
    """One scene: the objects, the head angles, the noise seed and what it holds."""

    index: int
    objects: tuple[ClutterObject, ...]
    head: tuple[float, float]
    seed: int
    stack: bool
    floor: bool


@dataclass(frozen=True)
class ClearTrialResult:
    """One strategy on one scene (see the module docstring); ``placed``: the objects the clear
    report says it placed, ``cleared`` those in the bin at the end (MuJoCo); ``false_placed``
    the rounds reported placed in which nothing arrived in the bin, ``unreported`` those in
    which something arrived but the report says otherwise; ``state``/``reason`` of the
    clear report; ``wall_s`` wall-clock time, ``sim_s`` simulated time."""

    scene: int
    strategy: str
    objects: int
    cleared: int
    placed: int
    rounds: int
    disturbing_picks: int
    contact_rounds: int
    off_table: int
    state: str
    reason: str
    wall_s: float
    sim_s: float
    rounds_detail: tuple[dict, ...] = field(default=(), repr=False)
    false_placed: int = 0
    unreported: int = 0


#: least gap (m) between the footprints of two objects that do not touch on purpose
SPACING = 0.02


def _footprint(o: ClutterObject) -> BoxObstacle:
    """``o``'s footprint as an upright box at its (x, y, yaw) (base frame; its height does
    not matter to :func:`~optgrasp.grasp.place.footprint_clearance`)."""
    c, s = math.cos(o.yaw), math.sin(o.yaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:2, 3] = (o.x, o.y)
    return BoxObstacle(T, np.asarray(o.size, float))


def draw_scene(index: int, rng: np.random.Generator) -> ClutterSpec:
    """Scene ``index``: 3-6 catalogue objects in :data:`CLUTTER_REGION`, the first two
    touching end to end (side by side along their narrow faces, two boxes longer than the
    gripper's opening leave no grasp of either: the fingers would have to pass between
    them); every third scene a stack (a small object on a flat one);
    every other scene seen from the view with more of the floor (both see some)."""
    (x0, x1), (y0, y1) = CLUTTER_REGION
    n = int(rng.integers(3, 7))
    stack = index % 3 == 0
    names = [str(nm) for nm in rng.choice(sorted(CATALOGUE), size=n)]
    # end to end along their long (x) axes, 1 mm apart, the pair across the table
    yaw = 0.5 * math.pi + float(rng.uniform(-0.4, 0.4))
    d = 0.5 * (CATALOGUE[names[0]].size[0] + CATALOGUE[names[1]].size[0]) + 0.001
    dx, dy = d * math.cos(yaw), d * math.sin(yaw)
    a = ClutterObject(names[0], float(rng.uniform(max(x0, x0 - dx), min(x1, x1 - dx))),
                      float(rng.uniform(y0, y1 - dy)), yaw)
    b = ClutterObject(names[1], a.x + dx, a.y + dy, yaw)
    objects = [a, b]
    if stack:
        bottom = str(rng.choice(FLAT))
        objects.append(ClutterObject(bottom, 0.0, 0.0))  # placed below
        objects.append(ClutterObject(str(rng.choice(ON_TOP)), 0.0, 0.0, on=len(objects) - 1))
    objects += [ClutterObject(nm, 0.0, 0.0) for nm in names[len(objects):]]
    for _ in range(50):
        placed = _scatter(objects, rng)
        if placed is not None:
            break
    else:
        raise InvalidInput(f"scene {index}: no free spots for {[o.name for o in objects]} in "
                           f"{CLUTTER_REGION} m")
    head = HEAD_FLOOR if index % 2 == 0 else HEAD_TABLE
    return ClutterSpec(index, tuple(placed), head, int(rng.integers(0, 2**31)), stack,
                       index % 2 == 0)


def _scatter(objects: list[ClutterObject], rng) -> list[ClutterObject] | None:
    """The objects after the touching pair at random free spots (:data:`SPACING` between
    footprints); a stacked one on its support. None when one finds no spot in 200 draws."""
    (x0, x1), (y0, y1) = CLUTTER_REGION
    out = list(objects[:2])
    for o in objects[2:]:
        if o.on is not None:
            s = out[o.on]
            out.append(ClutterObject(o.name, s.x, s.y, s.yaw + float(rng.uniform(-0.3, 0.3)),
                                     o.on))
            continue
        feet = [_footprint(p) for p in out if p.on is None]
        for _ in range(200):
            c = ClutterObject(o.name, float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)),
                              float(rng.uniform(-1.5, 1.5)))
            f = _footprint(c)
            if footprint_clearance(f.frame, f.extents, feet) > SPACING:
                out.append(c)
                break
        else:
            return None
    return out


def strategy_options(strategy: str) -> dict:
    """``pick`` options of ``strategy``: "clutter" the default pick (the grasp and the motion
    keep clear of the other objects and unexplained points), "blind" the same planner seeing
    only the table and the target, "thesis" the thesis strategy, blind too."""
    if strategy not in CLEAR_STRATEGIES:
        raise InvalidInput(f"strategy must be one of {CLEAR_STRATEGIES}, got {strategy!r}")
    if strategy == "clutter":
        return {}
    blind = {"avoid_obstacles": False}
    return {"planner": plan_thesis, **blind} if strategy == "thesis" else blind


#: a neighbour counts as disturbed when it moves more than this (m) or tilts more than
#: TOPPLED (rad) during a round
MOVED, TOPPLED = 0.02, math.radians(30.0)


def run_clear_trial(robot, spec: ClutterSpec, strategy: str, *, rate_hz: float = 100.0,
                    max_rounds: int = 10, settle_s: float = 0.5) -> ClearTrialResult:
    """Clear scene ``spec`` with ``strategy`` in MuJoCo and grade it from the physics."""
    options = strategy_options(strategy)
    clutter = build_clutter(robot, spec.objects, bin_region=BIN)
    reset(clutter.sim, Q_REST)
    clutter.place_all()
    camera = Kinect(clutter.sim)
    camera.look(*spec.head)
    motion = MotionSettings()
    arm = WatchedArm(clutter, open_width=motion.open_width, close_width=motion.close_width)
    arm.wait(settle_s)
    snapshots: list[np.ndarray] = []
    looks = [0]

    def look():
        looks[0] += 1
        cap = camera.capture(rng=spec.seed + looks[0])
        return cap.cloud.transform(cap.T_base_camera)

    def on_round(k: int) -> None:
        snapshots.append(clutter.poses())
        arm.round = k  # the contacts from here on belong to this round

    w0, s0 = time.perf_counter(), clutter.sim.data.time
    report = clear_table(robot, look, arm, BIN, rate_hz=rate_hz, max_rounds=max_rounds,
                         pick_options=options, on_round=on_round)
    snapshots.append(clutter.poses())
    rounds = [_grade_round(snapshots[r], snapshots[r + 1], arm.touched.get(r + 1, set()),
                           clutter, o, arm.rise.get(r + 1)) for r, o in enumerate(report.objects)]
    z = clutter.poses()[:, 2, 3]
    in_bin = clutter.in_bin()
    off = int(np.sum((z < clutter.sim.table.height - 0.05) & ~in_bin))
    return ClearTrialResult(spec.index, strategy, len(spec.objects), int(in_bin.sum()),
                            report.placed, len(report.objects),
                            sum(r["disturbed"] > 0 for r in rounds),
                            sum(r["contacts"] > 0 for r in rounds), off, report.state.value,
                            report.reason[:300], time.perf_counter() - w0,
                            float(clutter.sim.data.time - s0), tuple(rounds),
                            sum(r["placed"] and not r["arrived"] for r in rounds),
                            sum(r["arrived"] and not r["placed"] for r in rounds))


def _grade_round(before, after, touched: set[int], clutter, obj, rise=None) -> dict:
    """What one round did, from the body poses before and after it and the arm's contacts:
    the target (when the arm moved: the body that rose highest during the round, ``rise``
    (N,) m, so that an object put back where it stood is still the one taken; without it,
    or when nothing rose 2 cm, the one that moved most), the other bodies moved more
    than MOVED or tilted more than TOPPLED, the bodies other than the target the arm
    touched (0: the table, the floor or the bin), whether the report says placed and how
    many objects arrived in the bin, and the report's evidence."""
    shift = np.linalg.norm(after[:, :3, 3] - before[:, :3, 3], axis=1)
    cos = np.clip(np.einsum("ni,ni->n", before[:, :3, 2], after[:, :3, 2]), -1.0, 1.0)
    tilt = np.arccos(cos)
    executed = obj.pick is not None and bool(obj.pick.executions)
    lifted = rise is not None and float(np.max(rise)) > MOVED
    target = None if not executed else int(np.argmax(rise if lifted else shift))
    moved = (shift > MOVED) | (tilt > TOPPLED)
    others = [k for k in np.flatnonzero(moved) if k != target]
    target_body = None if target is None else int(clutter.bodies[target])
    contacts = sorted(b for b in touched if b != target_body)
    arrived = clutter.in_bin(after) & ~clutter.in_bin(before)
    return {"outcome": obj.outcome.value, "target": target, "disturbed": len(others),
            "moved": [int(k) for k in others], "contacts": len(contacts),
            "touched": contacts, "reason": obj.reason[:200],
            "placed": obj.placed, "arrived": int(arrived.sum()),
            "evidence": list(obj.evidence)}


class ClearRunner:
    """Runs ``(spec, strategy)`` items in a worker process (the robot loaded once there)."""

    def __init__(self, rate_hz: float = 100.0, max_rounds: int = 10) -> None:
        self.rate_hz, self.max_rounds = rate_hz, max_rounds
        self._robot = None

    def __getstate__(self) -> dict:
        return {"rate_hz": self.rate_hz, "max_rounds": self.max_rounds, "_robot": None}

    def __call__(self, item: tuple[ClutterSpec, str]) -> ClearTrialResult:
        from optgrasp.robot import load_robot

        if self._robot is None:
            self._robot = load_robot()
        spec, strategy = item
        return run_clear_trial(self._robot, spec, strategy, rate_hz=self.rate_hz,
                               max_rounds=self.max_rounds)


def run_one(runner: ClearRunner, item: tuple[ClutterSpec, str]) -> ClearTrialResult:
    """:func:`~optgrasp.parallel.run_trials`' function: ``runner(item)``."""
    return runner(item)


def cleared_table(results) -> dict[str, dict[str, tuple[int, int]]]:
    """strategy -> scene -> (objects cleared, objects), the shape of
    :func:`~optgrasp.sim.experiment.paired_test`'s table (scenes for objects)."""
    out: dict[str, dict[str, tuple[int, int]]] = {}
    for r in results:
        out.setdefault(r.strategy, {})[f"scene {r.scene}"] = (r.cleared, r.objects)
    return out
