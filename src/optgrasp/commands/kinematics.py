"""``optgrasp ik`` and ``optgrasp workspace``: the arm's kinematics from the command line."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from rich.table import Table

from optgrasp.commands.render import console
from optgrasp.commands.types import finite_float, float_in, int_in, output_file


def kinematic_summary(robot) -> Table:
    """A rich table of the robot's joints: limits (rad), velocity (rad/s), effort (N.m)."""
    t = Table(title=f"{robot.name}: {robot.base_frame} -> {robot.tip_frame}, {robot.nq} joints")
    for col in ("joint", "lower [rad]", "upper [rad]", "velocity [rad/s]", "effort [N.m]"):
        t.add_column(col, justify="left" if col == "joint" else "right")
    for i, name in enumerate(robot.joint_names):
        t.add_row(name, f"{robot.lower[i]:+.4f}", f"{robot.upper[i]:+.4f}",
                  f"{robot.velocity_limit[i]:.3f}", f"{robot.effort_limit[i]:.1f}")
    return t


def rpy_pose(x: float, y: float, z: float, roll: float, pitch: float, yaw: float) -> np.ndarray:
    """4x4 pose from a position (m) and roll-pitch-yaw (rad), R = Rz(yaw) Ry(pitch) Rx(roll)."""
    import pinocchio as pin

    T = np.eye(4)
    T[:3, :3] = pin.rpy.rpyToMatrix(roll, pitch, yaw)
    T[:3, 3] = (x, y, z)
    return T


def cmd_ik(args: argparse.Namespace) -> int:
    """Solve the inverse kinematics of one tool pose: position (m) and roll, pitch, yaw (rad)
    in the base frame (R = Rz(yaw) Ry(pitch) Rx(roll); tool z = approach)."""
    from optgrasp.ik.solve import solve_ik
    from optgrasp.robot import load_robot

    robot = load_robot(arm=args.arm)
    T = rpy_pose(args.x, args.y, args.z, args.roll, args.pitch, args.yaw)
    res = solve_ik(robot, T, method=args.method)
    con = console()
    t = Table(title=f"IK {res.method}: {res.status} in {res.time_s * 1e3:.3f} ms "
                    f"({res.iterations} iterations)", title_justify="left")
    t.add_column("joint")
    t.add_column("q [rad]", justify="right")
    t.add_column("lower", justify="right")
    t.add_column("upper", justify="right")
    if res.success:
        for name, q, lo, hi in zip(robot.joint_names, res.q, robot.lower, robot.upper,
                                   strict=True):
            t.add_row(name, f"{q:+.5f}", f"{lo:+.4f}", f"{hi:+.4f}")
        con.print(t)
        con.print(f"position error {res.position_error:.2e} m, orientation error "
                  f"{res.orientation_error:.2e} rad, thesis cost {res.cost:.4f}")
        return 0
    con.print(f"[red]{res.status}[/]: {res.detail}")
    return 1


def workspace_table(ws) -> Table:
    """A rich table of a workspace's volumes and the thesis prism's coverage."""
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


def cmd_workspace(args: argparse.Namespace) -> int:
    """Sample the workspace, write the map (.npz) and a PNG with top and side views."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from optgrasp.robot import load_robot
    from optgrasp.workspace import build_workspace
    from optgrasp.workspace_plot import plot_workspace

    npz, png = workspace_outputs(Path(args.out))
    con = console()
    robot = load_robot(arm=args.arm)
    with Progress(TextColumn("sampling configurations"), BarColumn(),
                  TextColumn("{task.completed:,}/{task.total:,}"), TimeElapsedColumn(),
                  transient=True, console=con) as bar:
        task = bar.add_task("samples", total=args.samples)
        ws = build_workspace(robot, n_samples=args.samples, voxel=args.voxel, cone_deg=args.cone,
                             seed=args.seed,
                             progress=lambda done, _: bar.update(task, completed=done))
    con.print(kinematic_summary(robot))
    con.print(workspace_table(ws))
    ws.save(npz)
    png = plot_workspace(ws, png)
    con.print(f"wrote {npz} and {png}")
    return 0


def workspace_outputs(out: Path) -> tuple[Path, Path]:
    """The ``.npz`` and ``.png`` paths of ``--out`` (a path without suffix; a trailing
    ``.npz`` or ``.png`` is dropped, any other dot is part of the name), checked first."""
    stem = out.with_suffix("") if out.suffix.lower() in (".npz", ".png") else out
    if stem.is_dir():
        from optgrasp.errors import InvalidInput

        raise InvalidInput(f"--out {str(out)!r} is a folder: give a path without suffix inside "
                           f"it, e.g. {str(stem / 'workspace')!r}")
    npz = output_file(stem.with_name(stem.name + ".npz"), "--out")
    png = output_file(stem.with_name(stem.name + ".png"), "--out")
    return npz, png


def add_ik_arguments(p: argparse.ArgumentParser) -> None:
    for name, unit in (("x", "m"), ("y", "m"), ("z", "m"), ("roll", "rad"), ("pitch", "rad"),
                       ("yaw", "rad")):
        p.add_argument(name, type=finite_float, help=f"{name} [{unit}], base frame")
    p.add_argument("--method", choices=("auto", "geometric", "nlp", "qp"), default="auto",
                   help="solver (default auto: geometric on Justina, NLP as fallback)")
    p.add_argument("--arm", choices=("right", "left"), default="right", help="Justina's arm")
    p.set_defaults(func=cmd_ik)


def add_workspace_arguments(p: argparse.ArgumentParser) -> None:
    from optgrasp.workspace import MAX_SAMPLES, MIN_VOXEL

    p.add_argument("--samples", type=int_in(1, MAX_SAMPLES), default=1_000_000,
                   help=f"configurations to sample, 1-{MAX_SAMPLES:,} (default 1,000,000)")
    p.add_argument("--voxel", type=float_in(MIN_VOXEL, 1.0, " m"), default=0.03,
                   help=f"voxel edge in m, {MIN_VOXEL}-1 (0.03)")
    p.add_argument("--cone", type=float_in(1e-3, 90.0, " deg"), default=30.0,
                   help="half-angle in degrees of the top-down and side approach cones (30)")
    p.add_argument("--arm", choices=("right", "left"), default="right", help="Justina's arm")
    p.add_argument("--seed", type=int_in(0, 2**63 - 1), default=0,
                   help="random seed >= 0 (default 0)")
    p.add_argument("--out", default="workspace", help="output path without suffix (workspace)")
    p.set_defaults(func=cmd_workspace)
