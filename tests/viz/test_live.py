"""show(): a live meshcat server on the loopback interface, stopped cleanly."""

from __future__ import annotations

import base64
import socket
import urllib.request
from pathlib import Path
from urllib.parse import urlparse

import pytest

from optgrasp.viz.live import show


def listening_addresses(port: int) -> set[str]:
    """Local addresses (hex, as in /proc/net/tcp*) listening on ``port``."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        path = Path(table)
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            addr, port_hex = fields[1].rsplit(":", 1)
            if int(port_hex, 16) == port and fields[3] == "0A":
                found.add(addr)
    return found


@pytest.fixture()
def live(robot, plan):
    viewer = show(plan=plan)
    yield viewer
    viewer.close()


def test_the_server_listens_on_loopback_only(live):
    url = urlparse(live.url)
    assert url.hostname == "127.0.0.1"
    assert urlparse(live.zmq_url).hostname == "127.0.0.1"
    if not Path("/proc/net/tcp").exists():
        pytest.skip("no /proc/net/tcp to inspect listening sockets")
    for port in (url.port, urlparse(live.zmq_url).port):
        assert listening_addresses(port) == {"0100007F"}, port  # 127.0.0.1, no IPv6, no 0.0.0.0


def test_the_page_and_the_scene_are_served(live, plan):
    with urllib.request.urlopen(live.url, timeout=10) as response:
        assert b"MeshCat.Viewer" in response.read()
    snapshot = live.static_html()
    # the server holds the chosen grasp's transform as it was sent
    from optgrasp.viz.scene import build_view

    view = build_view(plan=plan)
    packet = next(p for k, path, p in view.recorder.packets()
                  if path == "/meshcat/optgrasp/grasps/chosen" and k == "set_transform")
    assert base64.b64encode(packet).decode() in snapshot


def test_close_stops_the_server(robot, plan):
    viewer = show(plan=plan)
    port = urlparse(viewer.url).port
    with viewer:
        assert viewer.running
    assert not viewer.running and viewer.process.returncode is not None
    with socket.socket() as s:
        s.settimeout(1.0)
        assert s.connect_ex(("127.0.0.1", port)) != 0
    from optgrasp.viz.live import ViewerError

    with pytest.raises(ViewerError, match="the live viewer is closed"):
        viewer.static_html()
    viewer.close()  # closing again is harmless


def test_a_browser_on_the_live_page_shows_the_robot(robot, screenshot, standins):
    with show(robot=robot, q=standins.Q_GRASP) as viewer:
        img = screenshot(viewer.url)[30:]
    assert standins.orange_mask(img).sum() > 150
    assert standins.dark_mask(img).sum() > 10_000
