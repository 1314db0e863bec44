"""A client of the arm on a namespace host (test/netns.py) that lives across a network test.

:class:`HostClient` runs this file on a host as a process with one participant, kept for
the test's whole time. The process reads one JSON request per line on stdin and answers each
with one JSON line on stdout (``"done": true``), after event lines (``"event": ...``) where a
request has stages. Times are wall-clock seconds (``time.time()``), which every host of one
machine shares. Requests:

- ``{"op": "ik", "poses": [[x, y, z, yaw], ...], "timeout": s}``: one /scara/solve_ik call
  per pose (the project's client, which sends an unanswered request again every second);
- ``{"op": "move_joints", "positions": [...], "scaling": s, "timeout": s}`` and
  ``{"op": "follow", "points": [[t, q1, q2, d3, q4], ...], "timeout": s}``: one goal, its
  acceptance (event ``accepted``) and its result, or the stage that timed out, and how many
  times the result was asked for (``asked``);
- ``{"op": "states", "seconds": s}``: spin while /joint_states arrive;
- ``{"op": "until_states", "count": n, "timeout": s}``: spin until both subscriptions have
  ``n`` states;
- ``{"op": "until_ik", "pose": [...], "timeout": s}``: call until an answer comes; when it
  came (``answered``, or None).

Every answer carries what arrived on /joint_states meanwhile, on a reliable and on a
best-effort subscription (``states``), and when the number of /joint_states publishers this
participant knows of changed (``graph``).
"""

from __future__ import annotations

import json
import math
import os
import queue
import select
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from typing import IO, TYPE_CHECKING, Any

import rclpy
from builtin_interfaces.msg import Duration
from control_msgs.action import FollowJointTrajectory
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from scara_interfaces.action import MoveJoints
from scara_interfaces.srv import SolveIK
from scara_ros.client import POLL_SEC, call_service, spin_until_done
from scara_ros.core.names import JOINT_NAMES
from scara_ros.processes import exit_flushed

if TYPE_CHECKING:
    from netns import Host

STATES = "/joint_states"
QOS = {
    "reliable": QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE),
    "best_effort": QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT),
}
GRAPH_POLL_SEC = 0.1


class StateLog:
    """Arrivals on one /joint_states subscription: receive time, stamp, whether finite."""

    def __init__(self) -> None:
        self.arrivals: list[tuple[float, float, list[float], bool]] = []

    def receive(self, msg: JointState) -> None:
        values = [*msg.position, *msg.velocity, *msg.effort]
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        finite = all(map(math.isfinite, values))
        self.arrivals.append((time.time(), stamp, list(msg.position) if finite else [], finite))

    def summary(self) -> dict[str, Any]:
        """Arrivals since the last summary: when (s), their stamps (s), the finite ones'
        positions, and how many held a non-finite value."""
        arrivals, self.arrivals = self.arrivals, []
        return {
            "received": [a[0] for a in arrivals],
            "stamps": [a[1] for a in arrivals],
            "positions": [a[2] for a in arrivals if a[3]],
            "non_finite": sum(not a[3] for a in arrivals),
        }


class Client:
    """One node and executor: the IK client, both action clients, both state logs."""

    def __init__(self) -> None:
        rclpy.init()
        self.node = rclpy.create_node("scara_host_client")
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.ik = self.node.create_client(SolveIK, "/scara/solve_ik")
        self.move_joints = ActionClient(self.node, MoveJoints, "/scara/move_joints")
        self.follow = ActionClient(
            self.node, FollowJointTrajectory, "/scara_arm_controller/follow_joint_trajectory"
        )
        self.logs = {name: StateLog() for name in QOS}
        for name, qos in QOS.items():
            self.node.create_subscription(JointState, STATES, self.logs[name].receive, qos)
        self.publishers_seen = 0
        self.graph: list[tuple[float, int]] = []
        self.node.create_timer(GRAPH_POLL_SEC, self.watch_graph)

    def watch_graph(self) -> None:
        count = self.node.count_publishers(STATES)
        if count != self.publishers_seen:
            self.publishers_seen = count
            self.graph.append((time.time(), count))

    def spin_for(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=POLL_SEC)

    def answer(self, request: dict[str, Any]) -> dict[str, Any]:
        started = time.time()
        for log in self.logs.values():
            log.summary()  # what came before this request
        reply = getattr(self, f"op_{request['op']}")(request)
        graph, self.graph = self.graph, []
        states = {name: log.summary() for name, log in self.logs.items()}
        return {**reply, "started": started, "states": states, "graph": graph, "done": True}

    def op_states(self, request: dict[str, Any]) -> dict[str, Any]:
        self.spin_for(request["seconds"])
        return {}

    def op_ik(self, request: dict[str, Any]) -> dict[str, Any]:
        calls = []
        for pose in request["poses"]:
            began = time.monotonic()
            response = self.solve(pose, request["timeout"])
            calls.append(
                {
                    "seconds": time.monotonic() - began,
                    "positions": list(response.solution.position) if response else None,
                    "message": response.message if response else "no answer",
                }
            )
        return {"calls": calls}

    def op_until_states(self, request: dict[str, Any]) -> dict[str, Any]:
        deadline = time.monotonic() + request["timeout"]
        logs = self.logs.values()
        while any(len(log.arrivals) < request["count"] for log in logs):
            if time.monotonic() > deadline:
                break
            self.executor.spin_once(timeout_sec=POLL_SEC)
        return {}

    def op_until_ik(self, request: dict[str, Any]) -> dict[str, Any]:
        deadline = time.monotonic() + request["timeout"]
        while time.monotonic() < deadline:
            response = self.solve(request["pose"], min(1.0, deadline - time.monotonic()))
            if response is not None and response.success:
                return {"answered": time.time()}
        return {"answered": None}

    def solve(self, pose: list[float], timeout: float) -> SolveIK.Response | None:
        request = SolveIK.Request(yaw=pose[3])
        request.position.x, request.position.y, request.position.z = pose[:3]
        deadline = time.monotonic() + timeout
        while not self.ik.service_is_ready():
            if time.monotonic() > deadline:
                return None
            self.executor.spin_once(timeout_sec=POLL_SEC)
        return call_service(self.executor, self.ik, request, deadline - time.monotonic())

    def op_move_joints(self, request: dict[str, Any]) -> dict[str, Any]:
        goal = MoveJoints.Goal(
            positions=request["positions"], velocity_scaling=request.get("scaling", 1.0)
        )
        reply = self.run_goal(self.move_joints, goal, request["timeout"])
        if "result" in reply:
            result = reply.pop("result")
            reply.update(success=result.success, message=result.message)
            reply["final_positions"] = list(result.final_positions)
        return reply

    def op_follow(self, request: dict[str, Any]) -> dict[str, Any]:
        trajectory = JointTrajectory(joint_names=list(JOINT_NAMES))
        for t, *positions in request["points"]:
            point = JointTrajectoryPoint(positions=positions)
            point.time_from_start = Duration(sec=int(t), nanosec=round(t % 1 * 1e9))
            trajectory.points.append(point)
        goal = FollowJointTrajectory.Goal(trajectory=trajectory)
        reply = self.run_goal(self.follow, goal, request["timeout"])
        if "result" in reply:
            result = reply.pop("result")
            reply.update(error_code=result.error_code, message=result.error_string)
        return reply

    def run_goal(self, client: ActionClient, goal: Any, timeout: float) -> dict[str, Any]:
        """Send ``goal`` and wait for its result, all within ``timeout`` s: the stage reached
        ('server', 'accepted', 'result'), the wall times, the result and its status."""
        deadline = time.monotonic() + timeout
        while not client.server_is_ready():
            if time.monotonic() > deadline:
                return {"stage": "server"}
            self.executor.spin_once(timeout_sec=POLL_SEC)
        sent = time.time()
        future = client.send_goal_async(goal)
        if not spin_until_done(self.executor, future, deadline - time.monotonic()):
            return {"stage": "accepted", "sent": sent}
        handle = future.result()
        accepted = time.time()
        emit({"event": "accepted", "accepted": handle.accepted, "time": accepted})
        if not handle.accepted:
            return {"stage": "result", "sent": sent, "accepted": False}
        result, asked = self.wait_for_result(client, handle, deadline)
        reply = {"sent": sent, "accepted_at": accepted, "asked": asked}
        if result is None:
            return {**reply, "stage": "result"}
        return {**reply, "stage": "done", "ended": time.time(), **result}

    def wait_for_result(self, client: ActionClient, handle: Any, deadline: float):
        """The goal's status and result by ``deadline`` (or None), and how many times it
        was asked for: again whenever the server comes back to the graph (after the lease
        of a cut link expired, the first request's answer is lost)."""
        future, asked, server_seen = handle.get_result_async(), 1, True
        while not future.done() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=POLL_SEC)
            ready = client.server_is_ready()
            if ready and not server_seen:
                future, asked = handle.get_result_async(), asked + 1
            server_seen = ready
        if not future.done():
            return None, asked
        return {"status": future.result().status, "result": future.result().result}, asked


def emit(line: dict[str, Any]) -> None:
    print(json.dumps(line), flush=True)


def read_requests(requests: queue.Queue) -> None:
    for line in sys.stdin:
        requests.put(json.loads(line))
    requests.put(None)


def main() -> None:
    client = Client()
    requests: queue.Queue = queue.Queue()
    threading.Thread(target=read_requests, args=(requests,), daemon=True).start()
    emit({"event": "ready"})
    while True:
        try:
            request = requests.get_nowait()
        except queue.Empty:
            client.executor.spin_once(timeout_sec=POLL_SEC)
            continue
        if request is None:
            break
        emit(client.answer(request))
    client.node.destroy_node()  # before the executor's shutdown (rclpy 7.1 can spin for ever)
    rclpy.try_shutdown()
    exit_flushed(0)


def delivered(far: dict[str, Any], near: dict[str, Any]) -> float:
    """The share of the states a local subscriber (``near``, on the simulator's host) got
    that also reached ``far``, over the stamps both saw (``states`` of two answers)."""
    first = max(far["stamps"][0], near["stamps"][0])
    last = min(far["stamps"][-1], near["stamps"][-1])
    published = {stamp for stamp in near["stamps"] if first <= stamp <= last}
    return len(published.intersection(far["stamps"])) / len(published)


def has_line(text: bytes) -> bool:
    return b"\n" in text


def read_until(
    pipe: IO, enough: Callable[[bytes], bool], within: float, text: bytes = b""
) -> bytes:
    """``text`` and what a process then writes to ``pipe`` until ``enough(everything)``,
    within ``within`` s (else the test fails). Read from the pipe itself: a buffered reader
    may hold what the pipe no longer has, unseen by select."""
    deadline = time.monotonic() + within
    while not enough(text):
        left = deadline - time.monotonic()
        ready, _, _ = select.select([pipe], [], [], max(left, 0.0))
        assert ready and left > 0, f"nothing more within {within:g} s after {text[-2000:]!r}"
        chunk = os.read(pipe.fileno(), 1 << 20)
        assert chunk, f"the process closed its pipe after {text[-2000:]!r}"
        text += chunk
    return text


def popen_scara(host: Host, *args: str) -> subprocess.Popen:
    """`scara ARGS` started on ``host`` (python -m scara_ros.cli), its output piped."""
    command = [*host.prefix, sys.executable, "-m", "scara_ros.cli", *args]
    return subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=host.env()
    )


class HostClient:
    """This file running on ``host``, driven from the test: requests in, answers out."""

    def __init__(self, host: Host, ready_within: float = 60.0) -> None:
        self.errors = tempfile.TemporaryFile("w+")  # noqa: SIM115 (closed by close)
        self.process = subprocess.Popen(
            [*host.prefix, sys.executable, __file__],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self.errors,
            text=True,
            env=host.env(),
        )
        self.unread = b""
        assert self.read(ready_within)["event"] == "ready"

    def send(self, op: str, **fields: Any) -> None:
        self.process.stdin.write(json.dumps({"op": op, **fields}) + "\n")
        self.process.stdin.flush()

    def read(self, within: float) -> dict[str, Any]:
        """The next line the client prints, within ``within`` s (else the test fails)."""
        try:
            self.unread = read_until(self.process.stdout, has_line, within, self.unread)
        except AssertionError as error:
            raise AssertionError(f"host client: {error}\n{self.stderr()}") from None
        line, self.unread = self.unread.split(b"\n", 1)
        return json.loads(line)

    def answer(self, within: float) -> dict[str, Any]:
        """The answer to the request sent last, within ``within`` s; events are skipped."""
        deadline = time.monotonic() + within
        while not (line := self.read(max(deadline - time.monotonic(), 0.0))).get("done"):
            pass
        return line

    def ask(self, op: str, within: float, **fields: Any) -> dict[str, Any]:
        self.send(op, **fields)
        return self.answer(within)

    def stderr(self) -> str:
        self.errors.seek(0)
        return self.errors.read()

    def close(self) -> tuple[int, str]:
        """End the client (stdin closed); its exit status and what it printed on stderr."""
        self.process.stdin.close()
        try:
            self.process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        output = self.stderr()
        self.errors.close()
        return self.process.returncode, output


def connected(host: Host, ik_pose: list[float] | None = None) -> Iterator[HostClient]:
    """A client on ``host`` for a fixture, once it has an IK answer for ``ik_pose`` (x, y, z
    in m, yaw in rad) if one is given; after it, the client must end cleanly."""
    client = HostClient(host)
    if ik_pose is not None:
        answer = client.ask("until_ik", within=40, pose=ik_pose, timeout=30)
        assert answer["answered"], f"{host.netns} never reached the IK service"
    yield client
    status, errors = client.close()
    assert status == 0, errors


if __name__ == "__main__":
    main()
