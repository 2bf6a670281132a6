"""``optgrasp perceive FILE``: the table and the objects of a recorded point cloud."""

from __future__ import annotations

import argparse
from pathlib import Path

from optgrasp.commands.render import console, objects_table, plane_line
from optgrasp.commands.types import finite_float


def cmd_perceive(args: argparse.Namespace) -> int:
    """Find the table plane and every object on it in a point cloud file (.pcd, .ply,
    .npz). A camera-frame cloud is brought to Justina's base frame with --pan/--tilt;
    otherwise it is processed in its own frame."""
    from optgrasp.perception import load_cloud, perceive
    from optgrasp.perception.table import robot_table_prior

    con = console()
    cloud = load_cloud(args.file)
    robot = T = None
    if args.pan is not None or args.tilt is not None:
        from optgrasp.robot import load_robot

        robot = load_robot()
        T = robot.camera_pose(args.pan or 0.0, args.tilt or 0.0)
        if cloud.frame != "base":
            cloud = cloud.transform(T)
    # a base-frame cloud: the table is looked for where the arm can work (the robot's prior)
    scene = perceive(cloud, table_prior=robot_table_prior(robot) if robot is not None else "robot")
    con.print(f"{args.file}: {cloud.size:,} points ({int(cloud.valid.sum()):,} valid), "
              f"{cloud.frame} frame; perceived in {scene.time_total * 1e3:.1f} ms "
              f"(plane {scene.time_plane * 1e3:.1f} ms, objects {scene.time_objects * 1e3:.1f} ms)")
    con.print(plane_line(scene.plane))
    con.print(objects_table(scene))
    if args.html:
        from optgrasp.viz.export import export_html

        out = export_html(args.html, robot=robot, scene=scene, cloud=cloud)
        con.print(f"wrote {out.path} ({out.size_bytes / 1e6:.2f} MB)")
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", type=Path, help="point cloud: .pcd, .ply or .npz")
    p.add_argument("--pan", type=finite_float, default=None, help="head pan (rad) of the capture")
    p.add_argument("--tilt", type=finite_float, default=None,
                   help="head tilt (rad, positive looks down) of the capture")
    p.add_argument("--html", type=Path, default=None, help="also write a 3-D scene (HTML)")
    p.set_defaults(func=cmd_perceive)
