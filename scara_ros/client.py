"""Client-side helpers that keep one executor alive across calls.

``Executor.spin_until_future_complete`` builds a fresh wait-set generator on every call in
Jazzy's rclpy (its arguments differ each time), which costs milliseconds per call and
degrades as the abandoned generators pile up. Spinning ``spin_once`` with constant
arguments reuses one generator: round trips stay at transport cost.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from rclpy.client import Client
from rclpy.executors import Executor
from rclpy.task import Future

POLL_SEC = 0.05
DISCOVERY_POLL_SEC = 0.01  # rclpy's wait_for_service sleeps 0.25 s at once: a quarter second
RESEND_SEC = 1.0  # an idempotent request unanswered this long is sent again


def wait_until(ready: Callable[[], bool], timeout_sec: float) -> bool:
    """Poll ``ready`` (a client's ``service_is_ready``, an action client's
    ``server_is_ready``: discovery runs on DDS's threads) until True or ``timeout_sec``."""
    deadline = time.monotonic() + timeout_sec
    while not ready():
        if time.monotonic() >= deadline:
            return False
        time.sleep(DISCOVERY_POLL_SEC)
    return True


def spin_until_done(executor: Executor, future: Future, timeout_sec: float) -> bool:
    """Spin ``executor`` until ``future`` is done or ``timeout_sec`` passed; return done."""
    deadline = time.monotonic() + timeout_sec
    while not future.done() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=POLL_SEC)
    return future.done()


def spin_for(executor: Executor, seconds: float) -> None:
    """Spin ``executor`` for ``seconds``, handling whatever arrives."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=POLL_SEC)


def call_service(executor: Executor, client: Client, request: Any, timeout_sec: float) -> Any:
    """The answer of ``client`` to ``request`` within ``timeout_sec``, or None.

    A request sent right after the service was discovered can reach a server that has not
    yet matched this client's reply reader; rmw_fastrtps then drops the answer ("failed to
    send response"). So an unanswered request is sent again every RESEND_SEC: meant for
    idempotent services (IK, FK, Jacobian), where a second answer changes nothing.
    """
    deadline = time.monotonic() + timeout_sec
    while True:
        wait = min(RESEND_SEC, deadline - time.monotonic())
        future = client.call_async(request)
        if spin_until_done(executor, future, wait):
            return future.result()
        client.remove_pending_request(future)
        if time.monotonic() >= deadline:
            return None
