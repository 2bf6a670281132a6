"""``show(...)``: serve a scene live on 127.0.0.1 (meshcat server in a child process).

Nothing opens a browser or connects anywhere but the loopback interface:
open :attr:`LiveViewer.url` yourself. Close the viewer (or use it as a
context manager) to stop the server process.
"""

from __future__ import annotations

import os
import selectors
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import zmq
from numpy.typing import ArrayLike

from optgrasp.errors import OptgraspError
from optgrasp.viz.animation import DEFAULT_FPS
from optgrasp.viz.perception import MAX_POINTS
from optgrasp.viz.recorder import SceneRecorder
from optgrasp.viz.scene import SceneView, build_view

#: Seconds to wait for the server to start and for each command's reply.
START_TIMEOUT = 30.0
REPLY_TIMEOUT = 10.0


class ViewerError(OptgraspError):
    """The live viewer's server did not start or stopped answering."""


def _read_urls(proc: subprocess.Popen, deadline: float) -> dict[str, str]:
    """The ``zmq_url=`` and ``web_url=`` lines the server prints on start."""
    fd = proc.stdout.fileno()
    buffer = b""
    found: dict[str, str] = {}
    sel = selectors.DefaultSelector()
    sel.register(fd, selectors.EVENT_READ)
    try:
        while len(found) < 2:
            if time.monotonic() > deadline:
                raise ViewerError(f"the meshcat server did not start within {START_TIMEOUT} s")
            if not sel.select(timeout=0.1):
                if proc.poll() is not None:
                    raise ViewerError(f"the meshcat server exited with code {proc.returncode}")
                continue
            chunk = os.read(fd, 4096)
            if not chunk:
                proc.wait(timeout=5)
                raise ViewerError(f"the meshcat server exited with code {proc.returncode}")
            buffer += chunk
            *lines, buffer = buffer.split(b"\n")
            for line in lines:
                key, _, value = line.decode("utf-8", "replace").strip().partition("=")
                if key in ("zmq_url", "web_url"):
                    found[key] = value
    finally:
        sel.close()
    return found


class LiveViewer:
    """A running meshcat server on 127.0.0.1 holding a scene; ``url`` is its web page."""

    def __init__(self) -> None:
        src = str(Path(__file__).resolve().parents[2])
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join([src] + [p for p in [env.get("PYTHONPATH")] if p])
        self.process = subprocess.Popen(
            [sys.executable, "-u", "-m", "optgrasp.viz.server"], stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL, env=env, start_new_session=True)
        self._context = zmq.Context()
        self._socket = None
        self._drainer: threading.Thread | None = None
        try:
            urls = _read_urls(self.process, time.monotonic() + START_TIMEOUT)
            self.zmq_url, self.url = urls["zmq_url"], urls["web_url"]
            # keep the server's stdout pipe from filling up
            self._drainer = threading.Thread(target=self._drain, daemon=True)
            self._drainer.start()
            self._socket = self._context.socket(zmq.REQ)
            self._socket.setsockopt(zmq.LINGER, 0)
            self._socket.connect(self.zmq_url)
        except BaseException:
            self.close()
            raise

    def _drain(self) -> None:
        try:
            fd = self.process.stdout.fileno()
            while os.read(fd, 4096):
                pass
        except (OSError, ValueError):
            pass

    def _request(self, frames: list[bytes]) -> bytes:
        if self._socket is None:
            raise ViewerError("the live viewer is closed")
        self._socket.send_multipart(frames)
        if not self._socket.poll(int(REPLY_TIMEOUT * 1000)):
            raise ViewerError(f"the meshcat server did not answer within {REPLY_TIMEOUT} s")
        return self._socket.recv()

    def replay(self, recorder: SceneRecorder) -> None:
        """Send every recorded command to the server (and so to every open page)."""
        for kind, path, packet in recorder.packets():
            reply = self._request([kind.encode(), path.encode(), packet])
            if reply != b"ok":
                raise ViewerError(f"the meshcat server refused {kind} {path}: {reply!r}")

    def static_html(self) -> str:
        """The server's own snapshot of its scene as an HTML page."""
        return self._request([b"get_scene"]).decode("utf-8")

    @property
    def running(self) -> bool:
        return self.process.poll() is None

    def close(self) -> None:
        """Stop the server process and release the socket."""
        if self._socket is not None:
            self._socket.close(linger=0)
            self._socket = None
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout=5)
        if self._drainer is not None:
            self._drainer.join(timeout=5)  # the pipe ends with the process
            self._drainer = None
        if self.process.stdout is not None:
            self.process.stdout.close()
        if not self._context.closed:
            self._context.term()

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"LiveViewer(url={self.url!r}, running={self.running})"


def show(robot: Any = None, scene: Any = None, cloud: Any = None, plan: Any = None,
         trajectory: Any = None, *, q: ArrayLike | None = None,
         T_base_camera: ArrayLike | None = None, max_points: int = MAX_POINTS,
         fps: float = DEFAULT_FPS, camera_target: ArrayLike | None = None,
         camera_eye: ArrayLike | None = None, geometry: str = "visual",
         gripper: Any = None, view: SceneView | None = None) -> LiveViewer:
    """Serve the scene (built as :func:`~optgrasp.viz.scene.build_view` does, or the given
    ``view``) at ``LiveViewer.url`` on 127.0.0.1; close the returned viewer to stop it."""
    if view is None:
        view = build_view(robot, scene, cloud, plan, trajectory, q=q, T_base_camera=T_base_camera,
                          max_points=max_points, fps=fps, camera_target=camera_target,
                          camera_eye=camera_eye, geometry=geometry,
                          gripper=gripper)
    live = LiveViewer()
    try:
        live.replay(view.recorder)
    except BaseException:
        live.close()
        raise
    return live
