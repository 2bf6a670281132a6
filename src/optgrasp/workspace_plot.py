"""Top and side views of a workspace map, written to a PNG with matplotlib."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from optgrasp.workspace import THESIS_PRISM, TrapezoidPrism, Workspace

_LAYERS = (("any", "#c6dbef", "any approach"), ("side", "#4292c6", "side (horizontal) approach"),
           ("top_down", "#08306b", "top-down approach"))


def plot_workspace(ws: Workspace, path: str | Path, prism: TrapezoidPrism | None = THESIS_PRISM,
                   table_z: float | None = 0.75) -> Path:
    """Write a PNG with the top (x-y) and side (x-z) projections of ``ws``'s maps, the
    thesis' prism outline and the table height; returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    path = Path(path)
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.5), constrained_layout=True)
    lo = ws.origin
    hi = ws.origin + np.array(ws.shape) * ws.voxel
    views = ((axes[0], 2, (0, 1), "top view (x-y)", "y [m]"),
             (axes[1], 1, (0, 2), "side view (x-z)", "z [m]"))
    for ax, drop, (a, b), title, ylabel in views:
        for kind, colour, _ in _LAYERS:
            proj = ws.maps[kind].any(axis=drop).T.astype(float)
            ax.imshow(np.where(proj > 0, 1.0, np.nan), origin="lower",
                      extent=(lo[a], hi[a], lo[b], hi[b]), cmap=ListedColormap([colour]),
                      vmin=0, vmax=1, interpolation="nearest")
        if prism is not None:
            if b == 1:
                xs = [prism.x_min, prism.x_max_high, prism.x_max_high, prism.x_min, prism.x_min]
                ys = [prism.y_min, prism.y_min, prism.y_max, prism.y_max, prism.y_min]
            else:
                xs = [prism.x_min, prism.x_max_low, prism.x_max_high, prism.x_min, prism.x_min]
                ys = [prism.z_low, prism.z_low, prism.z_high, prism.z_high, prism.z_low]
            ax.plot(xs, ys, color="#d62728", lw=2)
        if table_z is not None and b == 2:
            ax.axhline(table_z, color="#8c564b", ls="--", lw=1.5)
        ax.set_title(title)
        ax.set_xlabel("x [m] (forward)")
        ax.set_ylabel(ylabel)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
    handles = [Patch(color=c, label=f"{label}: {ws.volume(k):.3f} m^3") for k, c, label in _LAYERS]
    if prism is not None:
        handles.append(Line2D([], [], color="#d62728", lw=2,
                              label=f"thesis prism: {prism.volume:.4f} m^3"))
    if table_z is not None:
        handles.append(Line2D([], [], color="#8c564b", ls="--", label=f"table top z = {table_z} m"))
    fig.legend(handles=handles, loc="lower center", ncol=3, bbox_to_anchor=(0.5, -0.12))
    fig.suptitle(f"{ws.robot} tool-point workspace: {ws.n_samples:,} samples, "
                 f"{ws.voxel * 100:.0f} cm voxels, grasp cones {ws.cone_deg:.0f} deg")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path
