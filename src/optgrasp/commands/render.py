"""Rich tables of the pipeline's results, shared by the commands."""

from __future__ import annotations

import numpy as np
from rich.console import Console
from rich.table import Table


def console() -> Console:
    """Rich console; 120 columns when the output is not a terminal (pipes, logs)."""
    probe = Console()
    return Console(highlight=False, width=None if probe.is_terminal else 120)


def _table(title: str, *columns: str) -> Table:
    t = Table(title=title, title_justify="left")
    for i, c in enumerate(columns):
        t.add_column(c, justify="left" if i == 0 else "right")
    return t


def _v(x, digits: int = 3) -> str:
    return " ".join(f"{v:+.{digits}f}" for v in np.asarray(x, float).ravel())


def objects_table(scene, chosen: int | None = None) -> Table:
    """One row per detected object: shape, box centre and extents (m), height, yaw (deg)."""
    frame = getattr(scene, "frame", "base")
    t = _table(f"{len(scene.objects)} objects on the table ({frame} frame)", "#", "shape",
               "points", "box centre [m]", "extents [m]", "height [m]", "yaw [deg]")
    for i, o in enumerate(scene.objects):
        yaw = np.degrees(np.arctan2(o.frame[1, 0], o.frame[0, 0]))
        mark = " <- picked" if i == chosen else ""
        t.add_row(f"{i}{mark}", o.shape, f"{len(o.indices):,}", _v(o.box_centre),
                  " ".join(f"{e:.3f}" for e in o.extents), f"{o.height:.3f}", f"{yaw:+.1f}")
    return t


def plane_line(plane) -> str:
    n = plane.normal
    return (f"table plane: normal ({_v(n)}), offset {plane.offset:+.4f} m, "
            f"{plane.inlier_count:,} inliers, {plane.iterations} iterations, "
            f"{plane.time_s * 1e3:.1f} ms ({plane.method})")


def plan_table(plan) -> Table:
    """The chosen grasp: family, pose, cost by term; then the alternatives and reasons."""
    t = _table(f"grasp: {plan.family} ({plan.label}), cost {plan.cost:.3f}, planned in "
               f"{plan.time_s * 1e3:.1f} ms", "", "value")
    t.add_row("tool position [m]", _v(plan.grasp_pose[:3, 3]))
    t.add_row("approach (tool z)", _v(plan.grasp_pose[:3, 2]))
    t.add_row("q grasp [rad]", _v(plan.q, 2))
    for name, value in plan.cost_terms.items():
        t.add_row(f"cost: {name}", f"{value:.4f}")
    t.add_row("alternatives", str(len(plan.alternatives)))
    for family, why in plan.reasons.items():
        t.add_row(f"{family}", why)
    return t


def trajectory_table(traj) -> Table:
    t = _table(f"trajectory: {len(traj.segments)} jerk-limited segments, {traj.duration:.2f} s, "
               f"planned in {traj.plan_time_s * 1e3:.2f} ms + {traj.check_time_s * 1e3:.1f} ms "
               "of collision checks", "segment", "duration [s]", "table clearance [mm]",
               "object clearance [mm]", "gripper")
    for s in traj.segments:
        c = s.clearance
        t.add_row(s.name, f"{s.duration:.2f}",
                  "-" if c.table is None else f"{c.table * 1e3:.1f}",
                  "-" if c.target is None else f"{c.target * 1e3:.1f}",
                  "" if s.gripper is None else f"{s.gripper.action} {s.gripper.width:.3f} m")
    return t


def execution_table(executions) -> Table:
    t = _table("execution on the bus", "stream", "status", "samples", "rate [Hz]",
               "deadline misses", "cycle median / p95 [ms]", "max following error [rad]")
    for i, e in enumerate(executions):
        t.add_row(str(i + 1), e.status, f"{e.n_sent}/{e.n_samples}",
                  f"{e.achieved_rate_hz:.1f}", str(e.deadline_misses),
                  f"{e.cycle_median_s * 1e3:.2f} / {e.cycle_p95_s * 1e3:.2f}",
                  f"{float(np.max(e.following_error_max)):.4f}")
    return t


def stages_table(report) -> Table:
    t = _table(f"pick: {report.state.value}", "stage", "ok", "time [ms]", "reason")
    for s in report.stages:
        t.add_row(s.stage.value, "yes" if s.ok else "NO", f"{s.time_s * 1e3:.1f}", s.reason)
    return t


def pick_report_tables(report) -> list:
    """Everything worth showing of a :class:`~optgrasp.pipeline.PickReport`, in order."""
    out: list = []
    if report.scene is not None:
        out.append(plane_line(report.scene.plane))
        out.append(objects_table(report.scene, report.object_index))
    if report.plan is not None and report.plan.success:
        out.append(plan_table(report.plan))
        if report.grasp_index:
            alt = report.plan.alternatives[report.grasp_index - 1]
            out.append(f"the motion to the best grasp collides: executing alternative "
                       f"{report.grasp_index}, {alt.label} (cost {alt.cost:.3f})")
    if report.trajectory is not None:
        out.append(trajectory_table(report.trajectory))
    if report.executions:
        out.append(execution_table(report.executions))
    out.append(stages_table(report))
    return out
