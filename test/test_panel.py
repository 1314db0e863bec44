"""The operator panel in a real browser (Debian's Chromium, driven by Playwright).

The three nodes and the panel run as processes; the test reads the page's own state
(``window.panel``) and checks it against ``/joint_states`` seen over DDS.
"""

from __future__ import annotations

import shutil
import socket
import time
from pathlib import Path

import numpy as np
import pytest
from arm import Arm
from conftest import NodeProcess

from scara_ros.core.arm.kinematics import forward, solve_ik
from scara_ros.core.arm.model import load_model

CHROMIUM = shutil.which("chromium")
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="no Chromium: make setup installs Debian's chromium where apt can"
)
MODEL = load_model()
SCREENSHOT = Path(__file__).resolve().parents[1] / "out" / "panel.png"
TARGET = (0.6, 0.3, 0.6, 0.0)  # x, y, z (m), yaw (rad): reachable
MOVING = 2e-4  # rad or m between 20 ms samples: a joint that moves (not a tracking tremor)


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        yield browser
        browser.close()


def open_panel(browser, panel: NodeProcess, port: int):
    """A page on the panel at ``port``, once the panel serves and has a joint state."""
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    deadline = time.monotonic() + 20.0
    while True:
        try:
            page.goto(f"http://127.0.0.1:{port}/")
            break
        except Exception:
            assert time.monotonic() < deadline, panel.log()
            time.sleep(0.2)
    page.wait_for_function("window.panel.state && window.panel.state.q", timeout=15000)
    return page


@pytest.fixture(scope="module")
def page(browser, simulator, ik_node, jacobian_node):
    port = free_port()
    panel = NodeProcess("scara_panel", "--ros-args", "-p", f"port:={port}")
    yield open_panel(browser, panel, port)
    status, output = panel.stop()
    assert status == 0, output
    assert f"http://127.0.0.1:{port}/" in output  # it says where it serves


def page_joints(page) -> np.ndarray:
    return np.array(page.evaluate("window.panel.state.q"))


def watch(page, seconds: float) -> np.ndarray:
    """The page's joint values every 20 ms for ``seconds``: (N, 4)."""
    seen = []
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        seen.append(page_joints(page))
        time.sleep(0.02)
    return np.array(seen)


def enter_pose(page, x, y, z, yaw) -> None:
    for field, value in zip(("#x", "#y", "#z", "#yaw"), (x, y, z, yaw), strict=True):
        page.fill(field, str(value))


@pytest.fixture
def arm(ros_client, simulator):
    arm = Arm(ros_client)
    arm.reset()
    return arm


def test_the_page_draws_the_arm_where_the_simulator_has_it(page, arm):
    arm.wait(0.5)
    np.testing.assert_allclose(page_joints(page), arm.positions()[-1], atol=1e-6)
    points = np.array(page.evaluate("window.panel.state.points"))
    tool, _ = forward(MODEL, arm.positions()[-1])
    np.testing.assert_allclose(points[-1], tool, atol=1e-6)  # drawn from the core's FK
    frames = page.evaluate("window.panel.frames")
    time.sleep(1.0)
    assert page.evaluate("window.panel.frames") - frames >= 30  # at least 30 frames a second
    assert page.evaluate("window.panel.state.missing") == []


def test_sequential_move_moves_one_joint_at_a_time_and_ends_at_the_target(page, arm):
    enter_pose(page, *TARGET)
    page.select_option("#target", "pose")
    page.click("#sequential")
    seen = watch(page, 6.0)
    moving = np.abs(np.diff(seen, axis=0)) > MOVING
    order = [int(np.argmax(row)) for row in moving if row.any()]
    firsts = [joint for k, joint in enumerate(order) if k == 0 or order[k - 1] != joint]
    assert firsts == sorted(firsts) and len(set(firsts)) >= 3, firsts  # in order, one by one
    assert (moving.sum(axis=1) <= 1).mean() > 0.95  # almost never two joints at once
    result = solve_ik(MODEL, np.array([TARGET[:3]]), np.array([TARGET[3]]), seed=seen[:1])
    arm.wait(0.3)
    np.testing.assert_allclose(seen[-1], result.q[0], atol=2e-3)
    np.testing.assert_allclose(arm.positions()[-1], seen[-1], atol=2e-3)
    assert "reached the target" in page.inner_text("#progress")


def test_simultaneous_move_moves_the_joints_together(page, arm):
    page.select_option("#target", "joints")
    for k, value in enumerate((0.4, 1.0, 0.12, -0.4), start=1):
        page.fill(f"#q{k}", str(value))
    page.click("#simultaneous")
    seen = watch(page, 4.0)
    moving = np.abs(np.diff(seen, axis=0)) > MOVING
    assert (moving.sum(axis=1) == 4).sum() >= 5  # all four at once, over many samples
    np.testing.assert_allclose(seen[-1], [0.4, 1.0, 0.12, -0.4], atol=2e-3)


def test_an_unreachable_target_shows_the_refusal_and_the_arm_stays(page, arm):
    before = page_joints(page)
    enter_pose(page, 1.5, 0.0, 0.6, 0.0)
    page.select_option("#target", "pose")
    page.click("#simultaneous")
    page.wait_for_function("document.getElementById('message').textContent.length > 0")
    assert "beyond the reach l1 + l2" in page.inner_text("#message")
    seen = watch(page, 0.5)
    np.testing.assert_allclose(seen, np.repeat([before], len(seen), axis=0), atol=1e-9, rtol=0)


def test_bad_input_from_the_page_is_refused_by_the_server(page, arm):
    page.select_option("#target", "joints")
    page.fill("#q2", "NaN")
    page.click("#simultaneous")
    page.wait_for_function("document.getElementById('message').textContent.includes('q2')")
    page.fill("#q2", "9")
    page.click("#sequential")
    page.wait_for_function("document.getElementById('message').textContent.includes('joint2')")


def test_stop_brakes_the_arm(page, arm):
    page.select_option("#target", "joints")
    for k, value in enumerate((2.0, 0.5, 0.0, 0.0), start=1):
        page.fill(f"#q{k}", str(value))
    page.fill("#scaling", "0.3")
    page.click("#simultaneous")
    time.sleep(1.0)
    page.click("#stop")
    time.sleep(1.5)
    still = watch(page, 0.5)
    assert np.abs(np.diff(still, axis=0)).max() < 1e-6  # at rest
    assert still[-1][0] < 1.9  # stopped short of the target
    page.fill("#scaling", "1.0")


def test_a_screenshot_for_the_readme(page, arm):
    enter_pose(page, *TARGET)
    page.click("#solve-ik")
    page.wait_for_function("document.getElementById('ik').textContent.includes('left')")
    page.select_option("#target", "pose")
    page.click("#sequential")
    time.sleep(1.6)  # mid-move: joint 2 turning
    SCREENSHOT.parent.mkdir(exist_ok=True)
    page.screenshot(path=str(SCREENSHOT))
    assert SCREENSHOT.stat().st_size > 10_000


def test_a_namespaced_arm_and_a_missing_node_are_shown(browser):
    """A panel in /arm1 follows that arm only, and says which of its nodes are missing."""
    namespace = ["--ros-args", "-r", "__ns:=/arm1"]
    simulator = NodeProcess("scara_joint_simulator", *namespace)
    port = free_port()
    panel = NodeProcess("scara_panel", *namespace, "-p", f"port:={port}")
    running = [panel, simulator]
    try:
        page = open_panel(browser, panel, port)
        missing = "document.getElementById('missing').textContent"
        page.wait_for_function(f"{missing}.includes('scara_ik_service')", timeout=10000)
        assert "scara_jacobian" in page.inner_text("#missing")
        running.append(NodeProcess("scara_ik_service", *namespace))
        page.wait_for_function(f"!{missing}.includes('scara_ik_service')", timeout=15000)
        running.remove(simulator)
        simulator.stop()
        page.wait_for_function(f"{missing}.includes('scara_joint_simulator')", timeout=10000)
        page.close()
    finally:
        for process in running:
            process.stop()


def test_scara_panel_prints_its_address_and_stops_on_sigint():
    port = free_port()
    command = NodeProcess("scara", "panel", "--ros-args", "-p", f"port:={port}")
    deadline = time.monotonic() + 20.0
    while f"http://127.0.0.1:{port}/" not in command.log():
        assert time.monotonic() < deadline, command.log()
        time.sleep(0.1)
    status, output = command.stop()
    assert status == 0, output
