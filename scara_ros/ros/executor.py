"""The simulator's executor (rclpy's MultiThreadedExecutor without its busy loop), and a
handover of work from other threads to it."""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, wait

from rclpy.executors import (
    ConditionReachedException,
    ExternalShutdownException,
    MultiThreadedExecutor,
    ShutdownException,
    TimeoutException,
)
from rclpy.node import Node
from rclpy.task import Task


class PoolExecutor(MultiThreadedExecutor):
    """A MultiThreadedExecutor that queues each ready task for its thread pool once.

    rclpy 7.1 (Jazzy) yields a task that waits in the pool's queue again and again, since it
    is neither executing nor done, and does so without waiting on the wait set: the spinning
    thread then loops holding the GIL and keeps every copy in its list of futures, until the
    callback threads, the physics thread among them, hardly run (ros2/rclpy#1452, fixed in
    rclpy 10.0.4). Here a task counts as executing from the moment it is queued.

    Each turn also lets another thread take the GIL first (``time.sleep(0)``): under a flood
    of requests the spinning thread rebuilds its wait set in Python over and over, and a
    thread that needs the GIL at a deadline (the physics loop) otherwise waits behind it.

    Its :meth:`shutdown` waits for the callbacks running on the pool (rclpy 7.1's waits for
    none): a node must outlive its callbacks.
    """

    def __init__(self, num_threads: int) -> None:
        super().__init__(num_threads=num_threads)
        self._running: set[Future] = set()  # submitted to the pool, not yet done

    def _spin_once_impl(
        self, timeout_sec: float | None = None, wait_condition: Callable[[], bool] = lambda: False
    ) -> None:
        time.sleep(0)  # hand the GIL to a thread waiting for it
        try:
            handler, _, _ = self.wait_for_ready_callbacks(timeout_sec, None, wait_condition)
        except (
            ExternalShutdownException,
            ShutdownException,
            TimeoutException,
            ConditionReachedException,
        ):
            return
        handler._executing = True  # queued: not to be yielded again until a thread runs it
        running = self._executor.submit(_run_queued, handler)
        self._running.add(running)
        running.add_done_callback(self._running.discard)
        self._futures.append(handler)
        for future in [future for future in self._futures if future.done()]:
            self._futures.remove(future)
            future.result()  # raise any exceptions

    def busy(self) -> bool:
        """True while a callback runs on the pool or a task waits to (a goal's result, say)."""
        with self._tasks_lock:
            waiting = any(not task.done() for task, _, _ in self._tasks)
        return waiting or bool(self._running)

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        """Stop spinning and wait up to ``timeout_sec`` (None: for ever) for the callbacks on
        the pool; True if they all ended."""
        super().shutdown(timeout_sec=0.0)
        self._executor.shutdown(wait=False)
        return not wait(list(self._running), timeout_sec).not_done


def _run_queued(task: Task) -> None:
    """Run ``task`` on a pool thread (its lock keeps a second run out)."""
    task._executing = False
    task()


class Handover:
    """Runs functions handed over from any thread in the node's executor instead.

    The physics thread must never log: an rclpy log call inspects its caller's source
    (``inspect.getframeinfo``), tens of milliseconds the first time, which stalled
    ``joint_states``. Its callbacks hand their work over here.
    """

    def __init__(self, node: Node) -> None:
        self._pending: deque[Callable[[], object]] = deque()
        self._guard = node.create_guard_condition(self._run)

    def __call__(self, function: Callable[[], object]) -> None:
        self._pending.append(function)
        self._guard.trigger()

    def _run(self) -> None:
        while self._pending:
            self._pending.popleft()()
