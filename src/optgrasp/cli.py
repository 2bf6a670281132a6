"""The ``optgrasp`` command line: one command, a subcommand per job.

Exit codes: 0 success, 1 the job ran but failed (e.g. no grasp found, a bus
error), 2 bad input (usage, files, values), 130 interrupted. Errors print one
line, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from optgrasp.errors import InvalidInput, OptgraspError

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line and exit code 2
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    from optgrasp import __version__
    from optgrasp.commands import bench, clear, demo, grasp, hardware, kinematics, perception

    p = _Parser(prog="optgrasp", description="Grasp planning from a point cloud of a table to "
                "the servos of a 7-DOF arm (reference robot: UNAM's Justina).")
    p.add_argument("--version", action="version", version=f"optgrasp {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    def add(name: str, summary: str, doc: str | None) -> argparse.ArgumentParser:
        return sub.add_parser(name, help=summary, description=doc)

    demo.add_arguments(add("demo", "the whole pick on an embedded synthetic table, simulated "
                           "servos, and an HTML scene", demo.cmd_demo.__doc__))
    clear.add_arguments(add("clear", "clear an embedded synthetic table into a bin on the "
                            "simulated servos", clear.cmd_clear.__doc__))
    perception.add_arguments(add("perceive", "find the table and the objects in a point cloud "
                                 "file", perception.cmd_perceive.__doc__))
    kinematics.add_ik_arguments(add("ik", "inverse kinematics of one tool pose",
                                    kinematics.cmd_ik.__doc__))
    grasp.add_plan_arguments(add("plan", "plan the grasp of a problem file (TOML)",
                                 grasp.cmd_plan.__doc__))
    grasp.add_tune_arguments(add("tune", "compare grasp-cost weights over problem files",
                                 grasp.cmd_tune.__doc__))
    kinematics.add_workspace_arguments(add("workspace", "characterise the arm's workspace "
                                           "(.npz map and PNG)", kinematics.cmd_workspace.__doc__))
    bench.add_arguments(add("bench", "run a benchmark (ik, perception, grasp, bus, trajectory)",
                            bench.cmd_bench.__doc__))
    hardware.add_sim_bus_arguments(add("sim-bus", "run the simulated servo chain on a "
                                       "pseudo-terminal", hardware.cmd_sim_bus.__doc__))
    hardware.add_servo_arguments(add("servo", "scan, read or switch the torque of real servos",
                                     "Talk to Dynamixel MX servos (Protocol 1.0) on a serial "
                                     "port."), _Parser)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``optgrasp`` console script; returns the exit code."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except InvalidInput as exc:
        print(f"optgrasp {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except (OptgraspError, OSError) as exc:
        print(f"optgrasp {args.command}: failed: {_one_line(exc)}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print(f"optgrasp {args.command}: interrupted", file=sys.stderr)
        return 130


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


if __name__ == "__main__":
    sys.exit(main())
