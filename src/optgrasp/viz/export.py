"""Write a scene to one self-contained HTML file (works offline), or serve it live on localhost.

The HTML page inlines meshcat's viewer (``meshcat/viewer/dist/main.min.js``,
about 0.85 MB) and the recorded scene as base64 msgpack packets that the
viewer replays on load; it loads nothing from the network.
"""

from __future__ import annotations

import base64
import html
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import meshcat
import numpy as np
from numpy.typing import ArrayLike

from optgrasp.errors import InvalidInput, OptgraspError
from optgrasp.viz.animation import DEFAULT_FPS
from optgrasp.viz.perception import MAX_POINTS
from optgrasp.viz.recorder import SceneRecorder
from optgrasp.viz.scene import SceneView, build_view

VIEWER_JS = Path(meshcat.__file__).resolve().parent / "viewer" / "dist" / "main.min.js"

_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
html, body {{ margin: 0; height: 100%; overflow: hidden; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>
{viewer_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var packets = [
{packets}
  ];
  for (var k = 0; k < packets.length; k++) {{
    var s = atob(packets[k]);
    var b = new Uint8Array(s.length);
    for (var i = 0; i < s.length; i++) b[i] = s.charCodeAt(i);
    viewer.handle_command_bytearray(b);
  }}
}})();
</script>
</body>
</html>
"""


@dataclass(frozen=True)
class ExportResult:
    """What :func:`export_html` wrote: ``size_bytes`` of the file, cloud points drawn,
    animation frames and duration (s)."""

    path: Path
    size_bytes: int
    n_points: int
    n_frames: int
    duration: float


def page(recorder: SceneRecorder, title: str = "optgrasp") -> str:
    """The HTML page that shows the recorded scene."""
    js = VIEWER_JS.read_text(encoding="utf-8")
    if "</script" in js.lower():
        raise OptgraspError(f"{VIEWER_JS} contains '</script' and cannot be inlined")
    lines = ",\n".join(f'    "{base64.b64encode(p).decode("ascii")}"'
                       for _, _, p in recorder.packets())
    return _PAGE.format(title=html.escape(title), viewer_js=js, packets=lines)


def _output_path(path: str | os.PathLike[str]) -> Path:
    try:
        out = Path(path)
    except TypeError as exc:
        raise InvalidInput(f"path must be a file path, got {path!r}") from exc
    if out.is_dir():
        raise InvalidInput(f"path {str(out)!r} is a directory; give a file name such as scene.html")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise InvalidInput(f"cannot write {str(out)!r}: directory {str(parent)!r} does not exist")
    return out


def export_html(path: str | os.PathLike[str], robot: Any = None, scene: Any = None,
                cloud: Any = None, plan: Any = None, trajectory: Any = None, *,
                q: ArrayLike | None = None, T_base_camera: ArrayLike | None = None,
                max_points: int = MAX_POINTS, fps: float = DEFAULT_FPS,
                camera_target: ArrayLike | None = None, camera_eye: ArrayLike | None = None,
                geometry: str = "visual", gripper: Any = None,
                title: str = "optgrasp") -> ExportResult:
    """Write one self-contained HTML file showing the given items (see
    :func:`~optgrasp.viz.scene.build_view` for their frames and defaults)."""
    out = _output_path(path)
    view = build_view(robot, scene, cloud, plan, trajectory, q=q, T_base_camera=T_base_camera,
                      max_points=max_points, fps=fps, camera_target=camera_target,
                      camera_eye=camera_eye, geometry=geometry,
                      gripper=gripper)
    return write_view(out, view, title)


def write_view(path: str | os.PathLike[str], view: SceneView,
               title: str = "optgrasp") -> ExportResult:
    """Write an already built :class:`SceneView` to an HTML file."""
    out = _output_path(path)
    data = page(view.recorder, title).encode("utf-8")
    out.write_bytes(data)
    return ExportResult(path=out, size_bytes=len(data), n_points=view.n_points,
                        n_frames=view.n_frames, duration=float(np.float64(view.duration)))
