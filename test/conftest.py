"""Shared fixtures: DDS isolation, node processes, and an rclpy client that keeps its executor."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

import pytest
from hypothesis import settings

from scara_ros.client import call_service
from scara_ros.dds import isolate_dds

# Property tests have no deadline: a 2-core machine running node tests beside them makes an
# example's wall time a measure of the load, not of the code (200 ms failed so under load).
settings.register_profile("scara", deadline=None)
settings.load_profile("scara")

isolate_dds()  # before any rclpy context: LOCALHOST discovery, a domain of this run's own

BIN = Path(sys.executable).parent
KINDS = ("core", "ros", "browser")  # markers of setup.cfg: each test module declares one


class KindedModule(pytest.Module):
    """A test module that fails collection unless its ``pytestmark`` names one kind."""

    def collect(self):
        marks = self.obj.__dict__.get("pytestmark", [])
        names = [mark.name for mark in (marks if isinstance(marks, list) else [marks])]
        kinds = [name for name in names if name in KINDS]
        if len(kinds) != 1:
            declared = ", ".join(kinds) or "no kind"
            raise self.CollectError(
                f"{self.path.name} declares {declared}: give it a module-level pytestmark"
                f" with one of pytest.mark.{', pytest.mark.'.join(KINDS)} (setup.cfg)"
            )
        return super().collect()


def pytest_pycollect_makemodule(module_path: Path, parent) -> pytest.Module:
    return KindedModule.from_parent(parent, path=module_path)


class NodeProcess:
    """A node entry point running as a child process, stopped with SIGINT.

    Its output goes to a file, not a pipe: a node that logs more than a pipe holds would
    block on its next write while nobody reads.
    """

    def __init__(
        self,
        entry_point: str,
        *args: str,
        env: dict[str, str] | None = None,
        prefix: Sequence[str] = (),
    ) -> None:
        self.command = [*prefix, str(BIN / entry_point), *args]
        self.output = tempfile.TemporaryFile("w+")  # noqa: SIM115 (closed by stop)
        self.process = subprocess.Popen(
            self.command, stdout=self.output, stderr=subprocess.STDOUT, text=True, env=env
        )

    def log(self) -> str:
        """Everything the node has printed so far (it keeps running)."""
        fd = self.output.fileno()
        return os.pread(fd, os.fstat(fd).st_size, 0).decode(errors="replace")

    def wait_for(self, *markers: str, timeout: float = 60.0) -> None:
        """Wait until the node has printed every one of ``markers`` (and half a second more:
        it then starts spinning); fail if it exits or takes longer than ``timeout``."""
        deadline = time.monotonic() + timeout
        while not all(marker in self.log() for marker in markers):
            assert self.process.poll() is None, self.log()
            assert time.monotonic() < deadline, f"not all of {markers} in:\n{self.log()}"
            time.sleep(0.1)
        time.sleep(0.5)

    def stop(self, timeout: float = 10.0) -> tuple[int, str]:
        """Send SIGINT, wait, and return the exit status and everything the node printed."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
        try:
            self.process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        self.output.seek(0)
        output = self.output.read()
        self.output.close()
        return self.process.returncode, output


class RosClient:
    """An rclpy node in its own context, with one executor kept for every call."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("scara_test_client", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._clients: dict[str, object] = {}

    def call(self, srv_type, name: str, request, timeout: float = 5.0):
        """Call service ``name`` and return its response (fails the test on a time-out)."""
        client = self._clients.get(name)
        if client is None:
            client = self._clients[name] = self.node.create_client(srv_type, name)
        assert client.wait_for_service(timeout_sec=timeout), f"{name} is not available"
        answer = call_service(self.executor, client, request, timeout)
        assert answer is not None, f"{name} did not answer"
        return answer

    def spin_until(self, condition, timeout: float = 5.0) -> bool:
        """Spin until ``condition()`` is true; return whether it became true in time."""
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.05)
        return True

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


@pytest.fixture(scope="module")
def ros_client() -> Iterator[RosClient]:
    client = RosClient()
    yield client
    client.close()


@pytest.fixture(scope="module")
def simulator() -> Iterator[NodeProcess]:
    """The joint simulator with its default parameters, for one test module."""
    yield from start_node("scara_joint_simulator")


@pytest.fixture(scope="module")
def ik_node() -> Iterator[NodeProcess]:
    """The IK service with its default parameters, for one test module."""
    yield from start_node("scara_ik_service")


@pytest.fixture(scope="module")
def jacobian_node() -> Iterator[NodeProcess]:
    """The Jacobian node with its default parameters, for one test module."""
    yield from start_node("scara_jacobian")


def start_node(entry_point: str, *args: str, prefix: Sequence[str] = ()) -> Iterator[NodeProcess]:
    """Generator body for node fixtures: start, hand over, then stop and check a clean exit."""
    node = NodeProcess(entry_point, *args, prefix=prefix)
    yield node
    status, output = node.stop()
    assert status == 0, f"{entry_point} exited with {status}:\n{output}"
