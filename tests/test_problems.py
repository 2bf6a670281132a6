from pathlib import Path

import numpy as np
import pytest

from optgrasp.cli import main
from optgrasp.errors import InvalidInput
from optgrasp.problems import ProblemError, build_scene, load_problem, plan_report, solve_problem

REPO = Path(__file__).resolve().parents[1]
SHIPPED = sorted((REPO / "problems").glob("*.toml"))
CATALOGUE_NAMES = ("cereal box", "juice box", "milk drink", "game controller", "chocolate bar",
                   "book", "paper bag")


def _text(renderable) -> str:
    from rich.console import Console

    con = Console(width=200, record=True)
    con.print(renderable)
    return con.export_text()


def test_every_thesis_object_has_a_problem_and_all_load():
    assert len(SHIPPED) >= 8
    names = set()
    for path in SHIPPED:
        p = load_problem(path)
        names |= {o.get("name") for o in p.scene.get("objects", [])}
    assert set(CATALOGUE_NAMES) <= names
    multi = load_problem(REPO / "problems" / "table_three_objects.toml")
    assert len(multi.scene["objects"]) == 3 and multi.select == "largest"
    assert multi.settings.families == ("top", "side")


def _plan_text(path, robot):
    problem = load_problem(path)
    plan, _, obj = solve_problem(problem, robot)
    return plan, _text(plan_report(problem, plan, obj))


def test_a_plan_is_found_and_reported(robot, capsys):
    plan, text = _plan_text(REPO / "problems" / "juice_box.toml", robot)
    assert plan.success
    assert "grasp found" in text and "pre-grasp q (rad)" in text and "cost" in text
    assert main(["plan", str(REPO / "problems" / "juice_box.toml")]) == 0
    assert "grasp found" in capsys.readouterr().out


def test_an_impossible_grasp_is_explained(robot, capsys):
    plan, text = _plan_text(REPO / "problems" / "large_book.toml", robot)
    assert not plan.success
    assert "no feasible grasp" in text and "too wide" in text
    assert main(["plan", str(REPO / "problems" / "large_book.toml")]) == 1


def test_largest_object_is_selected(robot):
    p = load_problem(REPO / "problems" / "table_three_objects.toml")
    _, objs = build_scene(p, robot)
    assert len(objs) == 3
    vols = [float(np.prod(o.extents)) for o in objs]
    assert vols[0] == max(vols)
    # the juice box (0.095 x 0.06 x 0.135 m) is the largest
    assert objs[0].height == pytest.approx(0.135, abs=0.015)


def _write(tmp_path, text, name="p.toml"):
    f = tmp_path / name
    f.write_text(text)
    return f


GOOD_SCENE = '[scene]\nobjects = [{ name = "juice box", x = 0.36, y = -0.22 }]\n'


@pytest.mark.parametrize("text, match", [
    ("colour = 1\n" + GOOD_SCENE, r"p.toml: colour: unknown key"),
    ("description = 'x'\n", r"p.toml: scene: missing"),
    (GOOD_SCENE + "[gripper]\nfinger_length = -0.1\n",
     r"p.toml: gripper: Gripper.finger_length must be >= 0 m"),
    (GOOD_SCENE + "[gripper]\nfinger_length = 'long'\n",
     r"p.toml: gripper.finger_length: must be a finite number, got 'long'"),
    (GOOD_SCENE + "[gripper]\nthumbs = 1\n", r"p.toml: gripper.thumbs: unknown key"),
    (GOOD_SCENE + "[weights]\ntravel = -1\n", r"p.toml: weights: GraspWeights.travel must be"),
    (GOOD_SCENE + "[weights]\nspeed = 1\n", r"p.toml: weights.speed: unknown key"),
    (GOOD_SCENE + "[solver]\nfamilies = ['pinch']\n", r"p.toml: solver: unknown grasp family"),
    (GOOD_SCENE + "[solver]\nmax_iter = 2.5\n", r"p.toml: solver.max_iter: must be an integer"),
    (GOOD_SCENE + "[object]\nselect = 'smallest'\n", r"p.toml: object.select: must be one of"),
    (GOOD_SCENE + "[object]\nindex = -1\n", r"p.toml: object.index: must be an integer >= 0"),
    ('[scene]\nobjects = [{ name = "juice box", x = "near", y = 0 }]\n',
     r"p.toml: scene.objects\[0\].x: must be a finite number, got 'near'"),
    ('[scene]\nobjects = [{ name = "juice box", y = 0 }]\n', r"scene.objects\[0\].x: missing"),
    ('[scene]\nobjects = [{ name = "vase", x = 0.3, y = 0 }]\n',
     r"scene.objects\[0\].name: 'vase' is not a catalogue object"),
    ('[scene]\nobjects = [{ shape = "box", size = [0.1, 0, 0.1], x = 0.3, y = 0 }]\n',
     r"scene.objects\[0\].size: must be three positive lengths"),
    ('[scene]\nkind = "mesh"\n', r"scene.kind: must be 'synthetic' or 'cloud'"),
    ('[scene]\nkind = "cloud"\n', r"scene.path: a cloud scene needs path"),
    ('[scene]\nobjects = []\n', r"scene.objects: a synthetic scene needs a non-empty array"),
    (GOOD_SCENE + "camera_pose = [1, 2]\n", r"scene.camera_pose: must have 16 numbers"),
    ("q_current = [0, 'a']\n" + GOOD_SCENE, r"p.toml: q_current\[1\]: must be a finite number"),
    ("[scene\n", r"p.toml: not valid TOML"),
    (GOOD_SCENE + "[solver]\ncylinder_sectors = 100000\n",
     r"p.toml: solver.cylinder_sectors: must be in \[1, 72\], got 100000"),
    (GOOD_SCENE + "[solver]\nstarts_per_family = 1000\n",
     r"p.toml: solver.starts_per_family: must be in \[1, 64\], got 1000"),
    (GOOD_SCENE + "[solver]\nmax_iter = 1000000\n",
     r"p.toml: solver.max_iter: must be in \[1, 10000\], got 1000000"),
    (GOOD_SCENE + "[weights]\ntravel = 1e300\n",
     r"p.toml: weights.travel: must be in \[0, 1e\+06\], got 1e\+300"),
    (GOOD_SCENE + "[weights]\njoint_alpha = 1e300\n",
     r"p.toml: weights.joint_alpha: must be in \[0, 1e\+06\], got 1e\+300"),
    (GOOD_SCENE + "[weights]\njoint = [1e300, 1, 1, 1, 1, 1, 1]\n",
     r"p.toml: weights.joint: each weight must be in \[0, 1e\+06\]"),
    (GOOD_SCENE + "[solver]\nlift_height = 0.05\n",
     r"p.toml: solver: PlannerSettings.min_lift_height 0.08 m must not exceed lift_height"),
    (GOOD_SCENE + "seed = -1\n", r"p.toml: scene.seed: must be in \[0, 2\*\*63 - 1\], got -1"),
])
def test_bad_problem_files_name_the_key_and_the_file(tmp_path, text, match, capsys):
    f = _write(tmp_path, text)
    with pytest.raises(ProblemError, match=match):
        load_problem(f)
    assert main(["plan", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("optgrasp plan: error: ") and str(f) in err[0]


def test_missing_file_and_impossible_selection(tmp_path, robot):
    with pytest.raises(ProblemError, match=r"no such problem file"):
        load_problem(tmp_path / "absent.toml")
    f = _write(tmp_path, GOOD_SCENE + "[object]\nselect = 'index'\nindex = 3\n")
    with pytest.raises(InvalidInput, match=r"object.index: 3 but perception found 1 object"):
        solve_problem(load_problem(f), robot)
    f = _write(tmp_path, GOOD_SCENE + "head = { pan = 0.0, tilt = 9.0 }\n")
    with pytest.raises(InvalidInput, match=r"scene.head: head angles"):
        solve_problem(load_problem(f), robot)


def test_weights_gripper_and_solver_reach_the_plan(tmp_path, robot):
    f = _write(tmp_path, "q_current = [0, 0, 0, 0, 0, 0, 0]\n" + GOOD_SCENE +
               "[gripper]\nmax_opening = 0.12\n[weights]\ntravel = 0.5\njoint_alpha = 0.8\n"
               "[solver]\nfamilies = 'side'\nlift_height = 0.05\nmin_lift_height = 0.05\n")
    p = load_problem(f)
    assert p.gripper.max_opening == 0.12 and p.weights.joint.alpha == 0.8
    plan, _, obj = solve_problem(p, robot)
    assert plan.success and plan.family == "side"
    assert plan.cost_terms["joint"] == pytest.approx(0.8 * np.abs(plan.q).sum())
    np.testing.assert_allclose(plan.lift_pose[:3, 3] - plan.grasp_pose[:3, 3], [0, 0, 0.05],
                               atol=1e-3)
    assert plan.settings["gripper"]["max_opening"] == 0.12
    assert "grasp found" in _text(plan_report(p, plan, obj))


def test_cloud_scene_with_head_angles(tmp_path, robot):
    from optgrasp.perception.cloud import save_npz
    from optgrasp.perception.synthetic import make_scene, place

    T = robot.camera_pose(0.0, 0.85)
    syn = make_scene([place("milk drink", 0.36, -0.18)], camera_pose=T, frame="camera", rng=1)
    save_npz(tmp_path / "milk.npz", syn.cloud)
    f = _write(tmp_path, '[scene]\nkind = "cloud"\npath = "milk.npz"\n'
               'head = { pan = 0.0, tilt = 0.85 }\n')
    plan, scene, obj = solve_problem(load_problem(f), robot)
    assert scene.frame == "base" and plan.success
    assert np.linalg.norm(obj.box_centre[:2] - [0.36, -0.18]) < 0.02
