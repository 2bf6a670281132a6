import pytest

from optgrasp.cli import main
from optgrasp.workspace import Workspace


def test_demo_prints_the_kinematic_summary_and_workspace(capsys):
    assert main(["demo", "--samples", "20000"]) == 0
    out = capsys.readouterr().out
    assert "right_arm_j7" in out
    assert "URDF vs DH" in out
    assert "prism covered" in out


def test_workspace_writes_map_and_png(tmp_path, capsys):
    out = tmp_path / "maps" / "ws"
    assert main(["workspace", "--samples", "20000", "--out", str(out)]) == 0
    ws = Workspace.load(out.with_suffix(".npz"))
    assert ws.n_samples == 20000 and ws.maps["any"].any()
    png = out.with_suffix(".png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert "wrote" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, match",
    [
        (["workspace", "--samples", "abc"], "argument --samples: not an integer: 'abc'"),
        (["workspace", "--samples", "0"], "must be >= 1, got 0"),
        (["workspace", "--voxel", "-1"], "must be a positive number, got -1"),
        (["workspace", "--arm", "middle"], "invalid choice: 'middle'"),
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


def test_errors_from_the_library_are_one_line(tmp_path, capsys, monkeypatch):
    import optgrasp.workspace as ws_mod
    from optgrasp.errors import InvalidInput

    def boom(*a, **k):
        raise InvalidInput("voxel must be a positive length in metres, got -1")

    monkeypatch.setattr(ws_mod, "build_workspace", boom)
    assert main(["workspace", "--samples", "10", "--out", str(tmp_path / "w")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["optgrasp workspace: error: voxel must be a positive length in metres, got -1"]
