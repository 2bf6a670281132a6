import re

import pytest

from optgrasp.cli import main
from optgrasp.commands.demo import DEMO_OBJECTS


def test_demo_runs_the_pick_and_writes_a_matching_html(tmp_path, capsys):
    html = tmp_path / "demo.html"
    assert main(["demo", "--html", str(html)]) == 0
    out = capsys.readouterr().out
    assert f"{len(DEMO_OBJECTS)} objects on the table (base frame)" in out
    assert "<- picked" in out
    assert "pick: done" in out and "final state: done" in out
    assert re.search(r"simulated chain: [\d,]+ goal positions written, 0 outside", out)
    for stage in ("perceive", "plan_grasp", "plan_motion", "execute", "close_gripper", "lift",
                  "verify"):
        assert stage in out
    motion = re.search(r"trajectory: \d+ jerk-limited segments, ([\d.]+) s", out)
    written = re.search(r"wrote .*demo.html \(([\d.]+) MB, ([\d,]+) points, ([\d.]+) s of motion",
                        out)
    assert motion and written
    assert float(written.group(3)) == float(motion.group(1))  # the animation is the trajectory
    text = html.read_text()
    assert html.stat().st_size / 1e6 == pytest.approx(float(written.group(1)), abs=0.01)
    assert "<script" in text
    assert not re.search(r"""(src|href)=["']https?://""", text)  # works offline
