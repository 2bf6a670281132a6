"""meshcat's server (ZeroMQ in, WebSocket and static files out) bound to 127.0.0.1 only.

meshcat's own bridge binds its ZeroMQ socket to 127.0.0.1 but its web server
(tornado's ``listen(port)``) to every interface; here the web application
listens on the loopback interface as well. Run as ``python -m
optgrasp.viz.server``: prints ``zmq_url=...`` and ``web_url=...`` and serves
until terminated.
"""

from __future__ import annotations

import sys
from typing import Any

import tornado.web
from meshcat.servers import zmqserver as mz

HOST = "127.0.0.1"


class _LoopbackApplication(tornado.web.Application):
    def listen(self, port: int, address: str | None = None, **kwargs: Any) -> Any:
        return super().listen(port, address=HOST, **kwargs)


class LoopbackBridge(mz.ZMQWebSocketBridge):
    """meshcat's ZMQ-WebSocket bridge with every socket on 127.0.0.1."""

    def __init__(self) -> None:
        super().__init__(zmq_url=None, host=HOST)

    def make_app(self) -> tornado.web.Application:
        return _LoopbackApplication([
            (r"/static/(.*)", mz.StaticFileHandlerNoCache,
             {"path": mz.VIEWER_ROOT, "default_filename": mz.VIEWER_HTML}),
            (r"/", mz.WebSocketHandler, {"bridge": self}),
        ])


def main() -> None:
    bridge = LoopbackBridge()
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    sys.exit(0)


if __name__ == "__main__":
    main()
