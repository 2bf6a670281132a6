"""The ``optgrasp`` command line.

Exit codes: 0 success, 1 the job ran but failed, 2 bad input (usage, files,
values). Errors print one line, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from optgrasp.errors import InvalidInput, OptgraspError

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line and exit code 2
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def _console():
    from rich.console import Console

    return Console(highlight=False)


def kinematic_summary(robot) -> "object":
    """A rich table of the robot's joints: limits (rad), velocity (rad/s), effort (N.m)."""
    from rich.table import Table

    t = Table(title=f"{robot.name}: {robot.base_frame} -> {robot.tip_frame}, {robot.nq} joints")
    for col in ("joint", "lower [rad]", "upper [rad]", "velocity [rad/s]", "effort [N.m]"):
        t.add_column(col, justify="left" if col == "joint" else "right")
    for i, name in enumerate(robot.joint_names):
        t.add_row(name, f"{robot.lower[i]:+.4f}", f"{robot.upper[i]:+.4f}",
                  f"{robot.velocity_limit[i]:.3f}", f"{robot.effort_limit[i]:.1f}")
    return t


def _workspace_with_progress(robot, n_samples: int, voxel: float, cone_deg: float, seed: int):
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from optgrasp.workspace import build_workspace

    with Progress(TextColumn("sampling configurations"), BarColumn(),
                  TextColumn("{task.completed:,}/{task.total:,}"), TimeElapsedColumn(),
                  transient=True) as bar:
        task = bar.add_task("samples", total=n_samples)
        return build_workspace(robot, n_samples=n_samples, voxel=voxel, cone_deg=cone_deg,
                               seed=seed, progress=lambda done, _: bar.update(task, completed=done))


def workspace_table(ws) -> "object":
    """A rich table of a workspace's volumes and the thesis prism's coverage."""
    from rich.table import Table

    from optgrasp.workspace import KINDS, THESIS_PRISM, prism_coverage

    t = Table(title=f"workspace: {ws.n_samples:,} samples in {ws.time_s:.2f} s, "
                    f"{ws.voxel * 100:.0f} cm voxels, grasp cones {ws.cone_deg:.0f} deg")
    for col in ("approach", "volume [m^3]", "x prism volume", "prism covered"):
        t.add_column(col, justify="left" if col == "approach" else "right")
    for kind in KINDS:
        v = ws.volume(kind)
        t.add_row(kind, f"{v:.3f}", f"{v / THESIS_PRISM.volume:.1f}",
                  f"{100 * prism_coverage(ws, kind=kind):.1f} %")
    return t


def cmd_demo(args: argparse.Namespace) -> int:
    """The main job on an embedded default, no hardware and no files needed."""
    from optgrasp.robot import load_robot

    con = _console()
    robot = load_robot()
    con.print(kinematic_summary(robot))
    rng = np.random.default_rng(args.seed)
    Q = robot.random_q(1000, rng)
    T_arm = np.linalg.inv(robot.dh_base_pose) @ robot.fk_batch(Q)
    err = float(np.abs(T_arm - robot.dh_fk(Q)).max())
    T0 = robot.fk(np.zeros(robot.nq))
    con.print(f"tool at q = 0: {np.round(T0[:3, 3], 4).tolist()} m (arm hanging down); "
              f"URDF vs DH on 1,000 random configurations: max |dT| = {err:.1e}")
    ws = _workspace_with_progress(robot, args.samples, 0.03, 30.0, args.seed)
    con.print(workspace_table(ws))
    return EXIT_OK


def cmd_workspace(args: argparse.Namespace) -> int:
    """Sample the workspace, write the map (.npz) and a PNG with top and side views."""
    from optgrasp.robot import load_robot
    from optgrasp.workspace_plot import plot_workspace

    con = _console()
    robot = load_robot(arm=args.arm)
    ws = _workspace_with_progress(robot, args.samples, args.voxel, args.cone, args.seed)
    con.print(workspace_table(ws))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    ws.save(out.with_suffix(".npz"))
    png = plot_workspace(ws, out.with_suffix(".png"))
    con.print(f"wrote {out.with_suffix('.npz')} and {png}")
    return EXIT_OK


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (np.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="optgrasp", description="Grasp planning from a point cloud of a table to "
                "the servos of a 7-DOF arm (reference robot: Justina).")
    from optgrasp import __version__

    p.add_argument("--version", action="version", version=f"optgrasp {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    d = sub.add_parser("demo", help="run the main job on an embedded default (no hardware)",
                       description=cmd_demo.__doc__)
    d.add_argument("--samples", type=_positive_int, default=1_000_000,
                   help="workspace samples (default 1,000,000)")
    d.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    d.set_defaults(func=cmd_demo)

    w = sub.add_parser("workspace", help="characterise the arm's workspace (.npz map and PNG)",
                       description=cmd_workspace.__doc__)
    w.add_argument("--samples", type=_positive_int, default=1_000_000,
                   help="configurations to sample (default 1,000,000)")
    w.add_argument("--voxel", type=_positive_float, default=0.03, help="voxel edge in m (0.03)")
    w.add_argument("--cone", type=_positive_float, default=30.0,
                   help="half-angle in degrees of the top-down and side approach cones (30)")
    w.add_argument("--arm", choices=("right", "left"), default="right", help="Justina's arm")
    w.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    w.add_argument("--out", default="workspace", help="output path without suffix (workspace)")
    w.set_defaults(func=cmd_workspace)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``optgrasp`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except InvalidInput as exc:
        print(f"optgrasp {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except (OptgraspError, OSError) as exc:
        print(f"optgrasp {args.command}: failed: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print(f"optgrasp {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
