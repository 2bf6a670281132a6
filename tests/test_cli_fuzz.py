"""Fuzzing the command line's argument checking: any argument text exits 0, 1 or 2 with
at most a one-line message, never a traceback."""

from __future__ import annotations

import argparse
import math
import os

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from optgrasp.cli import main
from optgrasp.commands.hardware import MAX_ID, servo_ids
from optgrasp.commands.types import finite_float, float_in, int_in, positive_int

#: OPTGRASP_FUZZ_SCALE=k runs k times the examples, drawn at random instead of the fixed set
SCALE = int(os.environ.get("OPTGRASP_FUZZ_SCALE", "1"))
EXAMPLES = 300 * SCALE
TOKENS = st.one_of(st.text(max_size=12), st.sampled_from(
    ["nan", "inf", "-inf", "1e309", "-0", "0x10", "1_000", " 1 ", "1e-400", "--", "-1"]),
    st.floats().map(repr), st.integers(-10**30, 10**30).map(str))


@settings(max_examples=EXAMPLES, deadline=None, derandomize=SCALE == 1)
@given(TOKENS)
def test_argument_types_accept_in_range_values_or_explain(text):
    for parse, ok in ((positive_int, lambda v: v >= 1),
                      (finite_float, math.isfinite),
                      (int_in(0, 10), lambda v: 0 <= v <= 10),
                      (float_in(1.0, 1000.0), lambda v: 1.0 <= v <= 1000.0)):
        try:
            value = parse(text)
        except argparse.ArgumentTypeError as exc:
            assert str(exc) and "\n" not in str(exc)
        else:
            assert ok(value)


@settings(max_examples=EXAMPLES, deadline=None, derandomize=SCALE == 1)
@given(st.text(max_size=20))
def test_servo_ids(text):
    try:
        ids = servo_ids(text)
    except argparse.ArgumentTypeError as exc:
        assert str(exc)
    else:
        assert ids and all(0 <= i <= MAX_ID for i in ids)


@settings(max_examples=100 * SCALE, deadline=None, derandomize=SCALE == 1,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # capsys is read each time
@given(st.lists(TOKENS, min_size=6, max_size=6))
def test_ik_with_any_six_arguments(capsys, args):
    try:
        code = main(["ik", *args])
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err.strip()
    assert code in (0, 1, 2)
    assert "Traceback" not in err and len(err.splitlines()) <= 1
