"""``optgrasp clear``: clear an embedded synthetic table into a bin with the simulated chain."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from optgrasp.commands.demo import DEMO_HEAD, simulated_arm
from optgrasp.commands.render import console
from optgrasp.commands.types import float_in, int_in, output_file
from optgrasp.hardware.samples import MAX_RATE_HZ

#: The embedded default (x, y in m, yaw rad): two milk drinks touching side by side, and a
#: game controller lying flat.
CLEAR_OBJECTS = (("milk drink", 0.42, -0.20, 0.0), ("milk drink", 0.42, -0.265, 0.0),
                 ("game controller", 0.40, -0.47, 0.3))


def default_bin():
    """The bin of the default: :data:`~optgrasp.clear.JUSTINA_BIN`."""
    from optgrasp.clear import JUSTINA_BIN

    return JUSTINA_BIN


def default_table(seed: int = 0, robot=None):
    """The synthetic table of the default, seen by the head."""
    from optgrasp.perception.synthetic import place
    from optgrasp.robot import load_robot
    from optgrasp.sim.tabletop import SyntheticTable

    robot = robot or load_robot()
    objects = [place(name, x, y, yaw) for name, x, y, yaw in CLEAR_OBJECTS]
    return SyntheticTable(objects, robot.camera_pose(*DEMO_HEAD), seed=seed)


def report_table(report):
    """One row per object tried: round, where it stood, outcome, why."""
    from optgrasp.commands.render import _table, _v

    t = _table(f"clear the table: {report.placed} placed in {len(report.objects)} tries",
               "round", "box centre [m]", "extents [m]", "outcome", "reason")
    for o in report.objects:
        t.add_row(str(o.round), _v(o.centre), " ".join(f"{e:.3f}" for e in o.extents),
                  o.outcome.value, o.reason[:160])
    return t


def cmd_clear(args: argparse.Namespace) -> int:
    """Clear the embedded default table (three of the thesis' objects, two of them touching)
    into a bin beside the robot on the simulated servo chain: perceive, pick the next object,
    place it in the bin, look again, until the table is empty; print the report per object.
    ``--view`` shows the whole sequence in the meshcat viewer (``--html`` writes it)."""
    from optgrasp.clear import clear_table
    from optgrasp.hardware.servo_map import load_servo_map
    from optgrasp.robot import load_robot

    if args.html:
        output_file(args.html, "--html")
    con = console()
    t0 = time.perf_counter()
    robot = load_robot()
    world = default_table(args.seed, robot)
    region = default_bin()
    names = ", ".join(n for n, *_ in CLEAR_OBJECTS)
    con.print(f"[bold]optgrasp clear[/]: {names} on a synthetic table; a bin at "
              f"{region.centre}; simulated Dynamixel chain at {args.rate:g} Hz", soft_wrap=True)
    with simulated_arm(robot, load_servo_map()) as (_, arm):
        with con.status("perceive -> pick -> place, until the table is empty"):
            report = clear_table(robot, world, arm, region, on_picked=world.take,
                                 on_put_back=world.put_back,
                                 rate_hz=args.rate, max_rounds=args.rounds)
    con.print(report_table(report))
    if args.html or args.view:
        _show(args, robot, report, region, con)
    style = "green" if report.success else "red"
    con.print(f"[{style}]final state: {report.state.value}[/] ({report.reason}); "
              f"{report.remaining} object(s) left on the table; "
              f"{time.perf_counter() - t0:.1f} s in all", soft_wrap=True)
    return 0 if report.success else 1


def _show(args, robot, report, region, con) -> None:
    from optgrasp.viz.sequence import clear_view

    view = clear_view(robot, report, region)
    if args.html:
        from optgrasp.viz.export import write_view

        out = write_view(args.html, view)
        con.print(f"wrote {out.path} ({out.size_bytes / 1e6:.2f} MB, {out.duration:.2f} s of "
                  "motion): open it in a browser", soft_wrap=True)
    if args.view:
        from optgrasp.viz.live import LiveViewer

        with LiveViewer() as live:
            live.replay(view.recorder)
            con.print(f"meshcat viewer: {live.url}; press Enter to close", soft_wrap=True)
            try:
                input()
            except EOFError:  # no terminal to wait on
                pass


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--view", action="store_true",
                   help="show the whole sequence in the meshcat viewer (needs a browser)")
    p.add_argument("--html", type=Path, default=None,
                   help="write the whole sequence as a self-contained HTML scene")
    p.add_argument("--rate", type=float_in(1.0, MAX_RATE_HZ, " Hz"), default=100.0,
                   help=f"control rate in Hz, 1-{MAX_RATE_HZ:g} (default 100)")
    p.add_argument("--rounds", type=int_in(1, 100), default=12,
                   help="most objects tried, 1-100 (default 12)")
    p.add_argument("--seed", type=int_in(0, 2**63 - 1), default=0,
                   help="noise seed of the synthetic clouds (>= 0)")
    p.set_defaults(func=cmd_clear)
