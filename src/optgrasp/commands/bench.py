"""``optgrasp bench NAME [ARGS]``: run one of the benchmark scripts of a source checkout."""

from __future__ import annotations

import argparse
import runpy
import sys
from pathlib import Path

from optgrasp.errors import InvalidInput

BENCHMARKS = ("ik", "perception", "grasp", "bus", "trajectory")


def benchmarks_dir() -> Path:
    """The ``benchmarks/`` folder beside ``src/`` (the benchmarks ship with the source)."""
    return Path(__file__).resolve().parents[3] / "benchmarks"


def cmd_bench(args: argparse.Namespace) -> int:
    """Run ``benchmarks/NAME.py`` with the remaining arguments (e.g. --quick, --out PATH);
    it prints its table and writes JSON."""
    script = benchmarks_dir() / f"{args.name}.py"
    if not script.is_file():
        raise InvalidInput(f"benchmark script {str(script)!r} not found: the benchmarks come "
                           "with the source checkout (pip install -e .)")
    argv = sys.argv
    sys.argv = [str(script), *args.args]
    try:
        runpy.run_path(str(script), run_name="__main__")
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    finally:
        sys.argv = argv
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", choices=BENCHMARKS, help="which benchmark")
    p.add_argument("args", nargs=argparse.REMAINDER,
                   help="arguments for the benchmark script (e.g. --quick)")
    p.set_defaults(func=cmd_bench)
