"""meshcat objects for the viewer's primitives, with reproducible ids.

meshcat names every geometry and material with a ``uuid1`` (host address and
clock); here ids come from a counter, so that the same scene always exports
to the same bytes. The viewer resolves ids within one ``set_object`` command
only, so restarting the counter for each scene is safe. Lengths in metres,
colours ``(r, g, b)`` in [0, 1].
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from pathlib import Path

import meshcat.geometry as mg
import numpy as np
import umsgpack
from numpy.typing import NDArray

from optgrasp.errors import InvalidInput
from optgrasp.viz.colors import hex_color

_ids = itertools.count()

#: three.js cylinders run along their y axis; this turns them onto z.
Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])


def _name(element: mg.SceneElement, prefix: str) -> mg.SceneElement:
    element.uuid = f"{prefix}-{next(_ids):06d}"
    return element


def reset_ids() -> None:
    """Restart the id counter (each exported scene starts from zero)."""
    global _ids
    _ids = itertools.count()


def material(rgb: Sequence[float], opacity: float = 1.0) -> mg.MeshPhongMaterial:
    """Phong material of colour ``rgb``; ``opacity`` < 1 makes it see-through."""
    return _name(mg.MeshPhongMaterial(color=hex_color(rgb), opacity=float(opacity),
                                      transparent=opacity < 1.0, depthWrite=opacity >= 1.0),
                 "mat")


def box(size: Sequence[float], rgb: Sequence[float], opacity: float = 1.0) -> mg.Mesh:
    """A box of full side lengths ``size`` (x, y, z), centred on its frame."""
    geometry = _name(mg.Box([float(s) for s in size]), "geo")
    return _name(mg.Mesh(geometry, material(rgb, opacity)), "obj")


def cylinder(radius: float, length: float, rgb: Sequence[float],
             opacity: float = 1.0) -> tuple[mg.Mesh, NDArray[np.float64]]:
    """A cylinder centred on its frame; returns the mesh and the transform that
    puts its axis on the frame's z (compose it after the frame's pose)."""
    geometry = _name(mg.Cylinder(float(length), float(radius)), "geo")
    return _name(mg.Mesh(geometry, material(rgb, opacity)), "obj"), Y_TO_Z


MESH_FORMATS = (".stl", ".obj", ".dae")


def mesh_file(path: str | Path, rgb: Sequence[float], opacity: float = 1.0) -> mg.Mesh:
    """A mesh read from an STL, OBJ or Collada file (its bytes are inlined in the scene)."""
    path = Path(path)
    kind = path.suffix.lower()
    if kind == ".stl":
        geometry = mg.StlMeshGeometry.from_file(str(path))
    elif kind in (".obj", ".dae"):
        geometry = mg.MeshGeometry(path.read_text(encoding="utf-8", errors="replace"), kind[1:])
    else:
        raise InvalidInput(f"mesh {str(path)!r}: only {', '.join(MESH_FORMATS)} files are drawn")
    return _name(mg.Mesh(_name(geometry, "geo"), material(rgb, opacity)), "obj")


class ColoredPoints(mg.Geometry):
    """Points with per-point uint8 RGB colours (a quarter of meshcat's float colours)."""

    def __init__(self, positions: NDArray[np.float32], colors: NDArray[np.uint8]):
        super().__init__()
        self.positions = np.ascontiguousarray(positions, dtype=np.float32)
        self.colors = np.ascontiguousarray(colors, dtype=np.uint8)

    def lower(self, object_data: dict) -> dict:
        def attribute(arr: np.ndarray, kind: str, code: int, normalized: bool) -> dict:
            return {"itemSize": 3, "type": kind, "normalized": normalized,
                    "array": umsgpack.Ext(code, arr.tobytes())}

        return {
            "uuid": self.uuid,
            "type": "BufferGeometry",
            "data": {"attributes": {
                "position": attribute(self.positions, "Float32Array", 0x17, False),
                "color": attribute(self.colors, "Uint8Array", 0x12, True),
            }},
        }


def points(positions: NDArray[np.float32], colors: NDArray[np.uint8], size: float) -> mg.Points:
    """Point cloud ``positions`` (N, 3) m with ``colors`` (N, 3) uint8, points ``size`` m wide."""
    geometry = _name(ColoredPoints(positions, colors), "geo")
    mat = _name(mg.PointsMaterial(size=float(size)), "mat")
    return _name(mg.Points(geometry, mat), "obj")


def segments(starts: NDArray[np.float64], ends: NDArray[np.float64],
             colors: NDArray[np.float64]) -> mg.LineSegments:
    """Line segments from ``starts`` to ``ends`` (N, 3), coloured ``colors`` (N, 3) RGB."""
    pos = np.stack([starts, ends], axis=1).reshape(-1, 3).astype(np.float32)
    col = np.repeat(np.asarray(colors, dtype=np.float32), 2, axis=0)
    geometry = _name(mg.PointsGeometry(pos.T, col.T), "geo")
    mat = _name(mg.LineBasicMaterial(vertexColors=True, linewidth=2.0), "mat")
    return _name(mg.LineSegments(geometry, mat), "obj")


def triad(scale: float) -> mg.LineSegments:
    """The frame's axes: x red, y green, z blue, ``scale`` m long."""
    ends = np.eye(3) * float(scale)
    return segments(np.zeros((3, 3)), ends, np.eye(3))
