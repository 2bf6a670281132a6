"""``optgrasp plan PROBLEM.toml`` and ``optgrasp tune PROBLEM.toml...``: grasps from problem
files."""

from __future__ import annotations

import argparse
from pathlib import Path

from optgrasp.commands.render import console


def cmd_plan(args: argparse.Namespace) -> int:
    """Load a problem file (scene, object, gripper, cost weights, solver settings), plan the
    grasp and print the plan with its cost by term and the reasons of infeasible families.
    Exit code 1 when no grasp is feasible."""
    from optgrasp.problems import load_problem, plan_report, solve_problem

    problem = load_problem(args.problem)
    plan, _, obj = solve_problem(problem)
    console().print(plan_report(problem, plan, obj))
    return 0 if plan is not None and plan.success else 1


def cmd_tune(args: argparse.Namespace) -> int:
    """Evaluate every combination of a grid of grasp-cost weights over problem files and
    print the trade-off per combination (feasible rate, mean thesis cost, mean joint
    travel, planning time), to pick the weights for a task."""
    from optgrasp.tuning import parse_grid, tune, tune_table

    console().print(tune_table(tune(list(args.problems), parse_grid(args.grid),
                                    workers=args.workers, ray_address=args.ray,
                                    progress=True)))
    return 0


def add_plan_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("problem", type=Path, help="problem file (see problems/*.toml)")
    p.set_defaults(func=cmd_plan)


def add_tune_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("problems", type=Path, nargs="+", help="problem files")
    p.add_argument("--grid", required=True,
                   help='weights to try, e.g. "travel=0,0.1,1;approach=0.1,0.3"')
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="evaluate the combinations on N local worker processes")
    p.add_argument("--ray", default=None, metavar="ADDRESS",
                   help='evaluate them on a Ray cluster ("local": start one here)')
    p.set_defaults(func=cmd_tune)
