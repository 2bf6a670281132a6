import subprocess
import sys
from pathlib import Path

import pytest

from optgrasp.cli import main
from optgrasp.commands.kinematics import rpy_pose
from optgrasp.workspace import Workspace

REPO = Path(__file__).resolve().parents[1]


def test_workspace_writes_map_and_png(tmp_path, capsys):
    out = tmp_path / "ws"
    assert main(["workspace", "--samples", "20000", "--out", str(out)]) == 0
    ws = Workspace.load(out.with_suffix(".npz"))
    assert ws.n_samples == 20000 and ws.maps["any"].any()
    png = out.with_suffix(".png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    text = capsys.readouterr().out
    assert "right_arm_j7" in text and "prism covered" in text and "wrote" in text


def test_ik_solves_a_pose_and_reports_unreachable(capsys):
    assert main(["ik", "0.4", "-0.25", "0.85", "0", "1.5708", "0"]) == 0
    out = capsys.readouterr().out
    assert "solved" in out and "position error" in out
    assert main(["ik", "2.0", "0", "1.0", "0", "0", "0"]) == 1
    assert "unreachable" in capsys.readouterr().out


def test_rpy_pose_matches_the_urdf_convention():
    T = rpy_pose(0.1, 0.2, 0.3, 0.0, 1.5707963267948966, 0.0)
    assert T[:3, 2] == pytest.approx([1.0, 0.0, 0.0], abs=1e-12)  # Ry(+90): z -> +x
    R = rpy_pose(0, 0, 0, 0.3, 0.0, 0.0)[:3, :3]
    assert R[2, 1] == pytest.approx(0.29552020666133955)  # Rx(roll): y -> (0, c, s)
    assert T[:3, 3].tolist() == [0.1, 0.2, 0.3]


def test_plan_prints_a_grasp(capsys):
    assert main(["plan", str(REPO / "problems" / "juice_box.toml")]) == 0
    assert "grasp found" in capsys.readouterr().out


def test_sim_bus_prints_the_device(capsys):
    assert main(["sim-bus", "--duration", "0.05"]) == 0
    out = capsys.readouterr()
    assert out.out.strip().startswith("/dev/pts/")
    assert "IDs 1, 2, 3, 4, 5, 6, 7, 8, 9, 10" in out.err


def test_servo_commands_against_the_simulated_chain(capsys):
    from optgrasp.hardware.sim import SimulatedChain

    with SimulatedChain() as chain:
        assert main(["servo", "scan", "--port", chain.port, "--ids", "1-3,9,20"]) == 0
        out = capsys.readouterr().out
        assert "3 servos" not in out and "4 servos" in out and "MX-106" in out and "MX-28" in out
        assert main(["servo", "torque", "on", "--port", chain.port, "--ids", "4"]) == 0
        assert chain.servo(4).get("torque_enable") == 1
        assert main(["servo", "read", "--port", chain.port, "--ids", "4,9"]) == 0
        out = capsys.readouterr().out
        assert "MX-64" in out and "MX-28" in out and " on " in out and "2048" in out
        assert main(["servo", "read", "--port", chain.port, "--ids", "42"]) == 1
        assert "no status packet from servo ID 42" in capsys.readouterr().err


def test_bench_runs_a_benchmark_script(tmp_path, capsys):
    out = tmp_path / "traj.json"
    assert main(["bench", "trajectory", "--quick", "--out", str(out)]) == 0
    assert out.is_file() and "ruckig" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, match",
    [
        (["workspace", "--samples", "abc"], "argument --samples: not an integer: 'abc'"),
        (["workspace", "--samples", "0"], "must be in [1, 100,000,000], got 0"),
        (["workspace", "--voxel", "-1"], "must be in [0.005, 1] m, got -1"),
        (["workspace", "--arm", "middle"], "invalid choice: 'middle'"),
        (["ik", "0.4", "-0.2", "abc", "0", "0", "0"], "argument z: not a number: 'abc'"),
        (["ik", "0.4", "-0.2", "nan", "0", "0", "0"], "argument z: must be finite, got nan"),
        (["ik", "0.4", "-0.2"], "the following arguments are required: z, roll, pitch, yaw"),
        (["ik", "0.4", "-0.2", "0.8", "0", "0", "0", "--method", "magic"], "invalid choice"),
        (["servo", "scan"], "the following arguments are required: --port"),
        (["servo", "read", "--port", "/dev/null", "--ids", "300"], "servo IDs must be 0-253"),
        (["servo", "fly"], "invalid choice: 'fly'"),
        (["bench", "speed"], "invalid choice: 'speed'"),
        (["demo", "--rate", "fast"], "argument --rate: not a number: 'fast'"),
        (["fly"], "invalid choice: 'fly'"),
        ([], "the following arguments are required: COMMAND"),
    ],
)
def test_bad_arguments_give_one_line_and_exit_2(argv, match, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert match in err


@pytest.mark.parametrize(
    "argv, match",
    [
        (["perceive", "missing.pcd"], "perceive: error: "),
        (["plan", "missing.toml"], ""),
        (["servo", "scan", "--port", "/dev/nonexistent-tty"], "cannot open serial port"),
        (["workspace", "--samples", "10", "--out", "/nonexistent/dir/ws"],
         "the folder '/nonexistent/dir' does not exist"),
    ],
)
def test_bad_files_give_one_line_and_a_nonzero_exit(argv, match, capsys):
    code = main(argv)
    assert code == 2
    captured = capsys.readouterr()
    lines = (captured.err or captured.out).strip().splitlines()
    assert len(lines) == 1
    assert match in lines[0]


def test_not_a_point_cloud(tmp_path, capsys):
    bad = tmp_path / "scene.pcd"
    bad.write_text("hello")
    assert main(["perceive", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "scene.pcd" in err[0]


def test_help_for_every_command():
    for cmd in ("demo", "perceive", "ik", "plan", "workspace", "bench", "sim-bus", "servo"):
        out = subprocess.run([sys.executable, "-m", "optgrasp.cli", cmd, "--help"],
                             capture_output=True, text=True, check=False)
        assert out.returncode == 0, cmd
        assert "usage: optgrasp " + cmd in out.stdout


def test_clear_empties_the_default_table_and_writes_the_sequence(tmp_path, capsys):
    import re

    from optgrasp.commands.clear import CLEAR_OBJECTS

    html = tmp_path / "clear.html"
    assert main(["clear", "--html", str(html)]) == 0
    out = capsys.readouterr().out
    assert f"{len(CLEAR_OBJECTS)} placed in {len(CLEAR_OBJECTS)} tries" in out
    assert out.count("placed in bin") == len(CLEAR_OBJECTS)
    assert "final state: empty" in out and "0 object(s) left on the table" in out
    written = re.search(r"wrote .*clear.html \(([\d.]+) MB, ([\d.]+) s of motion", out)
    assert written and float(written.group(2)) > 0
    text = html.read_text()
    assert "<script" in text and not re.search(r"""(src|href)=["']https?://""", text)


def test_clear_bad_arguments_exit_with_usage(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["clear", "--rounds", "0"])
    assert exc.value.code == 2
    assert "--rounds" in capsys.readouterr().err
