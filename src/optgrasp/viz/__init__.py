"""The 3-D viewer: meshcat scenes of the robot, the cloud, the table, objects, grasps and motion.

``export_html(path, robot=..., scene=..., cloud=..., plan=..., trajectory=...)``
writes one self-contained HTML file; ``show(...)`` serves the same scene live
on 127.0.0.1; ``build_view(...)`` / :class:`SceneView` build it step by step.
"""

from optgrasp.viz.export import ExportResult, export_html, write_view
from optgrasp.viz.grasp import GripperShape
from optgrasp.viz.live import LiveViewer, show
from optgrasp.viz.scene import SceneView, build_view

__all__ = ["ExportResult", "GripperShape", "LiveViewer", "SceneView", "build_view", "export_html",
           "show", "write_view"]
