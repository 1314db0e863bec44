"""Panel node: the seed's kinematics instrument as a live web page for one arm.

Entry point ``scara_panel`` (and ``scara panel``). Serves the page on ``host``:``port``
(127.0.0.1 by default: this machine only) and prints its address; it opens nothing by
itself. The page talks to the arm's nodes through this node (relative names: run it in the
arm's namespace, ``--ros-args -r __ns:=/arm1``), see :mod:`scara_ros.panel`.
"""

from __future__ import annotations

import asyncio

from aiohttp import web
from rclpy.node import Node

from scara_ros.core.model import ScaraModel, model_params
from scara_ros.core.params import ParamSpec
from scara_ros.nodes.params import declare, run
from scara_ros.nodes.stop import STOP
from scara_ros.panel.bridge import ArmBridge
from scara_ros.panel.web import make_app

PANEL_PARAMS = (
    ParamSpec(
        "host",
        "address the page is served on (127.0.0.1: this machine only; 0.0.0.0: every interface)",
        kind=str,
        read_only=True,
    ),
    ParamSpec("port", "TCP port of the page", kind=int, minimum=1, maximum=65535, read_only=True),
)
PARAMS_FILES = ("arm.yaml", "panel.yaml")
SHUTDOWN_TIMEOUT_SEC = 2.0  # for the requests in flight at a stop


class PanelNode(Node):
    """Holds the panel's parameters and the arm's geometry; the bridge does the talking."""

    def __init__(self) -> None:
        super().__init__("scara_panel")
        values = declare(self, model_params() + PANEL_PARAMS)
        self.model = ScaraModel.from_params(values)
        self.host, self.port = values["host"], values["port"]


def serve(node: PanelNode) -> None:
    """Serve the page until STOP (SIGINT or SIGTERM)."""
    bridge = ArmBridge(node)
    try:
        asyncio.run(serve_page(make_app(bridge, node.model), node.host, node.port))
    finally:
        bridge.stop()


async def serve_page(app: web.Application, host: str, port: int) -> None:
    """Serve ``app`` on ``host``:``port`` and print its address; until STOP."""
    loop = asyncio.get_running_loop()
    stopping = asyncio.Event()
    STOP.on_request(lambda: loop.call_soon_threadsafe(stopping.set))
    runner = web.AppRunner(app, handle_signals=False, shutdown_timeout=SHUTDOWN_TIMEOUT_SEC)
    await runner.setup()
    try:
        await web.TCPSite(runner, host, port).start()
        print(f"scara panel: http://{host}:{port}/", flush=True)
        await stopping.wait()
    finally:
        await runner.cleanup()


def main(args: list[str] | None = None) -> None:
    run(PanelNode, args, params_files=PARAMS_FILES, serve=serve)


if __name__ == "__main__":
    main()
