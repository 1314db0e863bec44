"""How a node process stops: SIGINT and SIGTERM request :data:`STOP`; every executor spun
with :func:`spin` returns at it, and work that waits (a goal in flight) ends at it, all while
the nodes and their context are still valid. :func:`scara_ros.ros.params.run` then
destroys the nodes and only then shuts the context down.

rclpy 7.1's own handlers are not used. On a signal its thread triggers the executors'
guard conditions and then shuts every context down (``rcl_shutdown``, with no Python
callbacks). An executor woken between the two finds its context still valid and waits again,
for ever, since nothing wakes it after the shutdown (3 of 125 SIGTERMs after bursts of IK
calls, ``benchmarks/bench_stop.py``: the hung node's last wake-up, by a guard condition, saw
its context valid; a second SIGTERM's found it shut down), or builds its next wait set on
the context being shut down (``RCLError: failed to initialize wait set``); and a goal ended
after the shutdown cannot publish its status (``feedback publisher is invalid``).

What follows STOP (destroying the nodes, shutting rclpy down) runs under
:func:`bounded_teardown`: a stall there ends the process within TEARDOWN_TIMEOUT_SEC (one
of 330 teardowns under load: 1.84 s in ``Node.destroy_node`` of the Jacobian node, while its
peers exited), instead of keeping ``scara bringup`` and its caller waiting.
"""

from __future__ import annotations

import faulthandler
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager

from rclpy.action import ActionClient, ActionServer
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node

from scara_ros.processes import exit_flushed
from scara_ros.ros.executor import PoolExecutor

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
STOP_TIMEOUT_SEC = 2.0  # for the callbacks running at STOP to end (a goal's within a period)
DRAIN_POLL_SEC = 0.05
ACTION_FLUSH_SEC = 0.2  # before an action's writers go (a client missed an abort without it)
EVENTS_POLL_SEC = 0.1
TEARDOWN_TIMEOUT_SEC = 1.0  # destroy_node + try_shutdown: under 0.2 s but 1 in 330 (load)


class StopRequest:
    """A one-way flag with callbacks (``wakers``) that run once, when it is set."""

    def __init__(self) -> None:
        self._set = threading.Event()
        self._lock = threading.Lock()
        self._wakers: list[Callable[[], object]] = []
        self.reason = ""  # what requested the stop, e.g. "SIGTERM"

    def requested(self) -> bool:
        return self._set.is_set()

    def on_request(self, waker: Callable[[], object]) -> None:
        """Call ``waker()`` when the stop is requested (at once if it has been)."""
        with self._lock:
            if not self._set.is_set():
                self._wakers.append(waker)
                return
        waker()

    def request(self, reason: str) -> None:
        """Set the flag (the first request's ``reason`` is kept) and run the wakers."""
        with self._lock:
            if self._set.is_set():
                return
            self.reason = reason
            self._set.set()
            wakers, self._wakers = self._wakers, []
        for waker in wakers:
            waker()


STOP = StopRequest()  # signals are the process's: so is the stop they request


def stop_on_signals(signums: Iterable[signal.Signals] = STOP_SIGNALS) -> None:
    """From now on, ``signums`` request STOP, whatever the main thread is doing (waiting in
    ``rcl_wait`` too): the interpreter's C handler writes each signal's number to a pipe that
    a thread of ours reads. Call from the main thread, before ``rclpy.init``, which must
    then install no handlers of its own (``SignalHandlerOptions.NO``)."""
    read_fd, write_fd = os.pipe()
    os.set_blocking(write_fd, False)
    for signum in signums:
        signal.signal(signum, _noted)
    signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)
    threading.Thread(target=_watch, args=(read_fd,), name="signals", daemon=True).start()


def _noted(_signum: int, _frame: object) -> None:
    """The Python-level handler: nothing to do, the pipe has the signal (see _watch)."""


def _watch(read_fd: int) -> None:
    signum = os.read(read_fd, 1)[0]
    STOP.request(signal.Signals(signum).name)


def spin(executor: Executor) -> None:
    """Spin ``executor`` until STOP is requested or its context shuts down (a PoolExecutor
    then until its callbacks have ended: :func:`drain`).

    Waits with STOP as the wait condition of rclpy's ``_spin_once_impl`` and a wake-up of
    the executor as STOP's waker: a request between the check and the wait leaves the guard
    condition triggered, so that wait returns at once. The arguments never change, so rclpy
    keeps one wait-set generator (see :mod:`scara_ros.client`).
    """
    STOP.on_request(executor.wake)
    requested = STOP.requested
    try:
        while not requested() and executor.context.ok():
            if isinstance(executor, Executor):
                executor._spin_once_impl(None, requested)
            else:  # rclpy's EventsExecutor (benchmarks only): it waits holding the GIL
                executor.spin_once(timeout_sec=EVENTS_POLL_SEC)
        if isinstance(executor, PoolExecutor):
            drain(executor)
    except ExternalShutdownException:  # the context shut down: stopping anyway
        pass


def drain(executor: PoolExecutor, timeout_sec: float = STOP_TIMEOUT_SEC) -> None:
    """Spin ``executor`` while it is busy, for at most ``timeout_sec``: the callbacks running
    at STOP end (a goal aborts within a feedback period), and what they leave runs (rclpy
    sends a goal's result from a task of the executor)."""
    deadline = time.monotonic() + timeout_sec
    while executor.busy() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=DRAIN_POLL_SEC)


def destroy(node: Node) -> None:
    """Destroy ``node`` and its action servers and clients. rclpy's ``destroy_node`` leaves
    them, and their handles keep the node's alive: its DDS participant, and the participant's
    shared-memory files in /dev/shm, outlived a simulator stopped by SIGINT (4 files a run)."""
    actions = [w for w in node.waitables if isinstance(w, ActionServer | ActionClient)]
    if actions:  # a goal's last result or status may still be on its way out of its writer
        time.sleep(ACTION_FLUSH_SEC)
    for action in actions:
        action.destroy()
    node.destroy_node()


@contextmanager
def bounded_teardown(program: str, timeout_sec: float = TEARDOWN_TIMEOUT_SEC) -> Iterator[None]:
    """Within, a stall of ``timeout_sec`` s ends the process with one line on stderr and
    status 0 (1 if no STOP was requested: the node failed): what is left then, destroying
    DDS entities once the work is done, is not worth keeping ``scara bringup`` and its
    caller waiting. If the main thread stalls in rcl or Fast DDS holding the GIL, no Python
    thread can run: faulthandler's C watchdog then ends the process after twice the time,
    with every thread's stack on stderr, and status 1."""
    timer = threading.Timer(timeout_sec, _end_stalled, args=(program, timeout_sec))
    timer.daemon = True
    timer.start()
    faulthandler.dump_traceback_later(2 * timeout_sec, exit=True)
    try:
        yield
    finally:
        timer.cancel()
        faulthandler.cancel_dump_traceback_later()


def _end_stalled(program: str, timeout_sec: float) -> None:
    print(
        f"{program}: stopped; teardown still running after {timeout_sec:g} s: exiting",
        file=sys.stderr,
    )
    exit_flushed(0 if STOP.requested() else 1)
