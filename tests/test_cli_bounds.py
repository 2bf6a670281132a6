"""Numbers that size work and output paths are checked before any work; exit codes 0/1/2."""

from __future__ import annotations

import time

import pytest

from optgrasp.cli import main
from optgrasp.hardware.sim import SimulatedChain


@pytest.mark.parametrize(
    "argv, match",
    [
        (["demo", "--rate", "1e6"], "argument --rate: must be in [1, 1000] Hz, got 1e6"),
        (["demo", "--rate", "0"], "must be in [1, 1000] Hz, got 0"),
        (["demo", "--seed", "-1"], "argument --seed: must be in [0, "),
        (["workspace", "--voxel", "1e-4"], "argument --voxel: must be in [0.005, 1] m, got 1e-4"),
        (["workspace", "--samples", "1e12"], "not an integer: '1e12'"),
        (["workspace", "--samples", "1000000000"], "must be in [1, 100,000,000]"),
        (["workspace", "--seed", "-1"], "argument --seed: must be in [0, "),
        (["workspace", "--cone", "91"], "must be in [0.001, 90] deg, got 91"),
    ],
)
def test_work_sizing_numbers_are_bounded(argv, match, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and match in err, err


def _refused_at_once(argv, capsys, match: str) -> None:
    t0 = time.monotonic()
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and match in err[0], err
    assert time.monotonic() - t0 < 60   # not after sampling or the whole pick


def test_demo_html_into_a_missing_folder_is_refused_first(capsys, monkeypatch):
    from optgrasp import pipeline

    def never(*args, **kwargs):
        raise AssertionError("the pick ran although the output path is bad")

    monkeypatch.setattr(pipeline, "pick", never)
    _refused_at_once(["demo", "--html", "/nonexistent/d.html"], capsys,
                     "--html '/nonexistent/d.html': the folder '/nonexistent' does not exist")


def test_workspace_out_is_checked_before_sampling(tmp_path, capsys, monkeypatch):
    from optgrasp import workspace

    def never(*args, **kwargs):
        raise AssertionError("sampled although the output path is bad")

    monkeypatch.setattr(workspace, "build_workspace", never)
    _refused_at_once(["workspace", "--out", str(tmp_path)], capsys, "is a folder")
    _refused_at_once(["workspace", "--out", str(tmp_path / "no" / "ws")], capsys,
                     "does not exist")


def test_workspace_out_keeps_dots_in_the_name(tmp_path, capsys):
    from optgrasp.commands.kinematics import workspace_outputs

    npz, png = workspace_outputs(tmp_path / "report.v2")
    assert (npz.name, png.name) == ("report.v2.npz", "report.v2.png")
    npz, png = workspace_outputs(tmp_path / "map.npz")
    assert (npz.name, png.name) == ("map.npz", "map.png")
    assert main(["workspace", "--samples", "2000", "--out", str(tmp_path / "ws.v2")]) == 0
    assert (tmp_path / "ws.v2.npz").is_file() and (tmp_path / "ws.v2.png").is_file()


def test_a_folder_as_the_problem_file_is_bad_input(tmp_path, capsys):
    assert main(["plan", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is a folder, not a problem file" in err[0]


def test_a_non_utf8_problem_file_is_bad_input(tmp_path, capsys):
    p = tmp_path / "latin1.toml"
    p.write_bytes('description = "caf\xe9"\n[scene]\n'.encode("latin-1"))
    assert main(["plan", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not UTF-8 text (byte 18: b'\\xe9')" in err[0]


def test_servo_read_prints_what_it_read_and_reports_the_missing(capsys):
    with SimulatedChain() as chain:
        assert main(["servo", "read", "--port", chain.port, "--ids", "1,3,200"]) == 1
    captured = capsys.readouterr()
    rows = [line for line in captured.out.splitlines() if line.strip().startswith("│")]
    assert any(" 1 " in r and "MX-106" in r for r in rows)
    assert any(" 3 " in r and "MX-106" in r for r in rows)
    assert any(" 200 " in r and "no reply" in r for r in rows)
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and "ID 200: no status packet from servo ID 200" in err[0]
