"""``optgrasp demo``: the whole pick on an embedded synthetic table and the simulated chain."""

from __future__ import annotations

import argparse
import time
from contextlib import contextmanager
from pathlib import Path

from optgrasp.commands.render import console, pick_report_tables
from optgrasp.commands.types import float_in, int_in, output_file
from optgrasp.hardware.samples import MAX_RATE_HZ

#: The embedded default: three of the thesis' objects on Justina's table (x, y in m, yaw rad).
DEMO_OBJECTS = (("juice box", 0.40, -0.25, 0.3), ("milk drink", 0.36, -0.45, 0.0),
                ("cereal box", 0.62, 0.05, -0.2))
DEMO_HEAD = (-0.3, 0.85)  # pan, tilt (rad): looking down at the table, right of centre
#: reply deadline allowance (s) of the simulated chain: its thread shares the machine with
#: the pick, so on a loaded machine a reply can take several ms where a real bus takes 1
SIM_LATENCY_S = 0.02


def demo_scene(seed: int = 0, robot=None):
    """The demo's synthetic scene: a table with :data:`DEMO_OBJECTS`, seen by the head."""
    from optgrasp.perception.synthetic import make_scene, place
    from optgrasp.robot import load_robot

    robot = robot or load_robot()
    objects = [place(name, x, y, yaw) for name, x, y, yaw in DEMO_OBJECTS]
    return make_scene(objects, camera_pose=robot.camera_pose(*DEMO_HEAD), rng=seed)


@contextmanager
def simulated_arm(robot, smap):
    """The simulated servo chain of ``smap`` on its bus (:data:`SIM_LATENCY_S` reply
    deadline) and a connected :class:`~optgrasp.hardware.arm.ArmDriver` of ``robot`` on it:
    yields (chain, arm); the bus and the chain close on exit."""
    from optgrasp.hardware.arm import ArmDriver
    from optgrasp.hardware.bus import DynamixelBus
    from optgrasp.hardware.sim import SimulatedChain

    with SimulatedChain(smap) as chain, DynamixelBus(chain.port, latency_s=SIM_LATENCY_S) as bus:
        arm = ArmDriver(bus, smap, robot.lower, robot.upper, robot.joint_names,
                        velocity_limit=robot.velocity_limit)
        arm.connect()
        yield chain, arm


def cmd_demo(args: argparse.Namespace) -> int:
    """The main job on an embedded default, needing no hardware and no files: a synthetic
    table with three of the thesis' objects, perceive, plan the grasp, plan the trajectory,
    execute it on the simulated servo chain, print the report and write an HTML scene."""
    from optgrasp.hardware.servo_map import load_servo_map
    from optgrasp.hardware.sim import goals_outside_limits
    from optgrasp.pipeline import pick
    from optgrasp.robot import load_robot

    if args.html:
        output_file(args.html, "--html")
    con = console()
    t0 = time.perf_counter()
    robot = load_robot()
    with con.status("rendering the synthetic Kinect cloud"):
        synthetic = demo_scene(args.seed, robot)
    names = ", ".join(n for n, *_ in DEMO_OBJECTS)
    con.print(f"[bold]optgrasp demo[/]: {robot.name}'s right arm, a 640x480 synthetic Kinect "
              f"cloud of a table with {names}; simulated Dynamixel chain at {args.rate:g} Hz")
    smap = load_servo_map()
    with simulated_arm(robot, smap) as (chain, arm):
        with con.status("perceive -> plan -> execute on the simulated chain"):
            report = pick(robot, synthetic.cloud, driver=arm, rate_hz=args.rate)
        goals = chain.goal_log
        outside = goals_outside_limits(goals, smap, robot.lower, robot.upper)
    for table in pick_report_tables(report):
        con.print(table)
    con.print(f"simulated chain: {len(goals):,} goal positions written, {len(outside)} outside "
              "the joint limits", soft_wrap=True)
    if args.html:
        from optgrasp.viz.export import export_html

        out = export_html(args.html, robot=robot, scene=report.scene, cloud=report.cloud,
                          plan=report.plan, trajectory=report.trajectory)
        con.print(f"wrote {out.path} ({out.size_bytes / 1e6:.2f} MB, {out.n_points:,} points, "
                  f"{out.duration:.2f} s of motion): open it in a browser", soft_wrap=True)
    style = "green" if report.success else "red"
    con.print(f"[{style}]final state: {report.state.value}[/] ({report.reason}); "
              f"{time.perf_counter() - t0:.1f} s in all", soft_wrap=True)
    return 0 if report.success else 1


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--html", type=Path, default=Path("demo.html"),
                   help="where to write the 3-D scene (default demo.html)")
    p.add_argument("--no-html", dest="html", action="store_const", const=None,
                   help="do not write the HTML scene")
    p.add_argument("--rate", type=float_in(1.0, MAX_RATE_HZ, " Hz"), default=100.0,
                   help=f"control rate in Hz, 1-{MAX_RATE_HZ:g} (default 100)")
    p.add_argument("--seed", type=int_in(0, 2**63 - 1), default=0,
                   help="noise seed of the synthetic cloud (>= 0)")
    p.set_defaults(func=cmd_demo)
