"""A stand-in for meshcat's server window: records the scene instead of sending it.

meshcat's ``Visualizer(window=...)`` forwards every command to ``window.send``.
:class:`SceneRecorder` keeps, for each path, the last object, transform and
animation and every property, exactly what the meshcat server remembers, so
the recorded commands can be replayed into a live viewer or inlined into a
static HTML page without starting any server.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import umsgpack

from optgrasp.errors import InvalidInput


@dataclass
class _Node:
    object: bytes | None = None
    transform: bytes | None = None
    properties: list[bytes] = field(default_factory=list)
    animation: bytes | None = None


def _split(path: str) -> tuple[str, ...]:
    return tuple(p for p in path.split("/") if p)


class SceneRecorder:
    """Collects meshcat commands (``set_object``, ``set_transform``, ``set_property``,
    ``set_animation``, ``delete``) as msgpack packets, in first-use order of their paths."""

    def __init__(self) -> None:
        self._nodes: dict[tuple[str, ...], _Node] = {}

    def send(self, command: Any) -> None:
        """Record one meshcat command object (anything with a ``lower()`` method)."""
        data = command.lower()
        kind = data["type"]
        path = _split(data["path"])
        if kind == "delete":
            for key in [k for k in self._nodes if k[: len(path)] == path]:
                del self._nodes[key]
            return
        packet = umsgpack.packb(data)
        node = self._nodes.setdefault(path, _Node())
        if kind == "set_object":
            node.object = packet
            node.properties = []
        elif kind == "set_transform":
            node.transform = packet
        elif kind == "set_property":
            node.properties.append(packet)
        elif kind == "set_animation":
            node.animation = packet
        else:
            raise InvalidInput(f"unknown meshcat command type {kind!r}")

    def packets(self) -> Iterator[tuple[str, str, bytes]]:
        """``(command type, path, msgpack packet)`` in replay order: objects, then their
        properties, then transforms; animations last (their targets must exist)."""
        animations = []
        for path, node in self._nodes.items():
            name = "/" + "/".join(path)
            if node.object is not None:
                yield "set_object", name, node.object
            for p in node.properties:
                yield "set_property", name, p
            if node.transform is not None:
                yield "set_transform", name, node.transform
            if node.animation is not None:
                animations.append(("set_animation", name, node.animation))
        yield from animations

    def __len__(self) -> int:
        return sum(1 for _ in self.packets())

    def paths(self) -> list[str]:
        """Every recorded path, e.g. ``"/meshcat/optgrasp/robot/right_arm_j1"``."""
        return ["/" + "/".join(p) for p in self._nodes]

    def decoded(self, path: str) -> dict[str, Any]:
        """The recorded commands at ``path``, unpacked (for inspection and tests)."""
        node = self._nodes.get(_split(path))
        if node is None:
            raise KeyError(path)
        out: dict[str, Any] = {"properties": [umsgpack.unpackb(p) for p in node.properties]}
        for name in ("object", "transform", "animation"):
            packet = getattr(node, name)
            out[name] = None if packet is None else umsgpack.unpackb(packet)
        return out
