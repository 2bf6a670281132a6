"""Fuzzing the problem-file parser: any bytes give a Problem or a ProblemError."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from optgrasp.problems import Problem, ProblemError, load_problem

#: OPTGRASP_FUZZ_SCALE=k runs k times the examples, drawn at random instead of the fixed set
SCALE = int(os.environ.get("OPTGRASP_FUZZ_SCALE", "1"))
EXAMPLES = 300 * SCALE
_DIR = Path(tempfile.mkdtemp(prefix="og-problem-fuzz-"))

SCENE = '[scene]\nobjects = [{ name = "juice box", x = 0.36, y = -0.22 }]\n'
KEYS = ["cylinder_sectors", "starts_per_family", "max_iter", "lift_height", "travel",
        "approach", "joint_alpha", "seed", "noise", "index", "select", "finger_length"]
VALUES = st.one_of(st.integers(-2**70, 2**70), st.floats(allow_nan=False), st.booleans(),
                   st.text(max_size=5).map(lambda t: '"' + t.replace('"', "").replace("\\", "")
                                            + '"'),
                   st.just("[1, 2]"), st.just("{}"))


def _load(data: bytes):
    path = _DIR / "p.toml"
    path.write_bytes(data)
    try:
        return load_problem(path)
    except ProblemError:
        return None


@settings(max_examples=EXAMPLES, deadline=None, derandomize=SCALE == 1)
@given(st.binary(max_size=300))
def test_random_bytes(data):
    out = _load(data)
    assert out is None or isinstance(out, Problem)


@settings(max_examples=EXAMPLES, deadline=None, derandomize=SCALE == 1)
@given(st.sampled_from(["solver", "weights", "scene", "object", "gripper"]),
       st.sampled_from(KEYS), VALUES)
def test_one_key_of_any_value(table, key, value):
    val = str(value).lower() if isinstance(value, bool) else value
    if isinstance(val, float):
        val = repr(val).replace("inf", "inf")
    text = SCENE.replace("[scene]\n", f"[scene]\n{key} = {val}\n") if table == "scene" else \
        SCENE + f"[{table}]\n{key} = {val}\n"
    out = _load(text.encode())
    assert out is None or isinstance(out, Problem)
