"""Panel node: the seed's kinematics instrument as a live web page for one arm.

Entry point ``scara_panel`` (and ``scara panel``). Serves the page on ``host``:``port``
(127.0.0.1 by default: this machine only) and prints its address; it opens nothing by
itself. The page talks to the arm's nodes through this node (relative names: run it in the
arm's namespace, ``--ros-args -r __ns:=/arm1``), see :mod:`scara_ros.panel`.
"""

from __future__ import annotations

import asyncio
import errno
import socket

from aiohttp import web
from rclpy.node import Node

from scara_ros.core.arm.model import ScaraModel
from scara_ros.panel.bridge import ArmBridge
from scara_ros.panel.web import make_app
from scara_ros.ros.params import StartError, declare, run
from scara_ros.ros.schema import PANEL_PARAMS
from scara_ros.ros.stop import STOP

SHUTDOWN_TIMEOUT_SEC = 2.0  # for the requests in flight at a stop


class PanelNode(Node):
    """Holds the panel's parameters and the arm's geometry; the bridge does the talking."""

    def __init__(self) -> None:
        super().__init__("scara_panel")
        values = declare(self, PANEL_PARAMS)
        self.model = ScaraModel.from_params(values)
        self.host, self.port = values["host"], values["port"]
        self.socket = listen(self.host, self.port)


def listen(host: str, port: int) -> socket.socket:
    """A TCP socket listening on ``host``:``port``, or StartError saying which to change."""
    try:
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        return socket.create_server((host, port), family=family, backlog=128)
    except socket.gaierror:
        raise StartError(f"host {host!r} is not an address: pass --ros-args -p host:=A") from None
    except OSError as error:
        if error.errno == errno.EADDRINUSE:
            problem = f"port {port} on {host} is in use: pass --ros-args -p port:=N"
        else:
            problem = f"cannot listen on {host}:{port}: {error.strerror}: pass -p host:=A, port:=N"
        raise StartError(problem) from None


def serve(node: PanelNode) -> None:
    """Serve the page until STOP (SIGINT or SIGTERM)."""
    bridge = ArmBridge(node)
    try:
        asyncio.run(serve_page(make_app(bridge, node.model), node))
    finally:
        bridge.stop()


async def serve_page(app: web.Application, node: PanelNode) -> None:
    """Serve ``app`` on the node's socket and print its address; until STOP."""
    loop = asyncio.get_running_loop()
    stopping = asyncio.Event()
    STOP.on_request(lambda: loop.call_soon_threadsafe(stopping.set))
    runner = web.AppRunner(app, handle_signals=False, shutdown_timeout=SHUTDOWN_TIMEOUT_SEC)
    await runner.setup()
    try:
        await web.SockSite(runner, node.socket).start()
        print(f"scara panel: http://{node.host}:{node.port}/", flush=True)
        await stopping.wait()
    finally:
        await runner.cleanup()


def main(args: list[str] | None = None) -> None:
    run(PanelNode, args, serve=serve)


if __name__ == "__main__":
    main()
