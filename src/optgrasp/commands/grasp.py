"""``optgrasp plan PROBLEM.toml``: plan a grasp from a problem file."""

from __future__ import annotations

import argparse
from pathlib import Path

from optgrasp.commands.render import console


def cmd_plan(args: argparse.Namespace) -> int:
    """Load a problem file (scene, object, gripper, cost weights, solver settings), plan the
    grasp and print the plan with its cost by term and the reasons of infeasible families."""
    from optgrasp.problems import run_plan

    report, code = run_plan(args.problem)
    console().print(report)
    return code


def add_plan_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("problem", type=Path, help="problem file (see problems/*.toml)")
    p.set_defaults(func=cmd_plan)
