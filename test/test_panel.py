"""The operator panel in a real browser (Debian's Chromium, driven by Playwright).

The three nodes and the panel run as processes; the test reads the page's own state
(``window.panel``) and checks it against ``/joint_states`` seen over DDS.
"""

from __future__ import annotations

import re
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
pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        CHROMIUM is None, reason="no Chromium: make setup installs Debian's chromium where apt can"
    ),
]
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
    try:
        yield open_panel(browser, panel, port)
    finally:  # also when the page does not open: no panel outlives the module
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
    jog = "{op: 'jog', kind: 'joint', axis: 2.7, speed: 0.1}"  # not a joint: not jogged as 2
    page.evaluate(f"window.panel.socket.send(JSON.stringify({jog}))")
    refusal = "joint axis 2.7 must be 0 to 3"
    page.wait_for_function(f"document.getElementById('message').textContent.includes('{refusal}')")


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


# --- what the page says matches what is so (issue 19, item 5) ------------------------------

RECORD = """id => {
  const element = document.getElementById(id), seen = [];
  (window.seen = window.seen || {})[id] = seen;
  new MutationObserver(() => seen.push(element.textContent))
    .observe(element, { childList: true, characterData: true, subtree: true });
}"""
PERCENT = re.compile(r"(\d+) %")


def record(page, element_id: str) -> None:
    """Keep every text the element ``element_id`` shows from now on (see :func:`recorded`)."""
    page.evaluate(RECORD, element_id)


def recorded(page, element_id: str) -> list[str]:
    """The texts shown since :func:`record`, each once per change."""
    texts = page.evaluate(f"window.seen[{element_id!r}]")
    return [text for k, text in enumerate(texts) if k == 0 or texts[k - 1] != text]


def this_move(lines: list[str]) -> list[str]:
    """The move lines from the first of the move just sent (before it: the previous one's)."""
    start = next(k for k, line in enumerate(lines) if "accepted" in line or "moving" in line)
    return lines[start:]


def percentages(lines: list[str]) -> list[int]:
    return [int(match[1]) for line in lines if (match := PERCENT.search(line))]


def move_to_the_end(page, mode: str) -> None:
    """Click the ``mode`` move button; return once the page says this move has ended."""
    record(page, "progress")
    page.click(f"#{mode}")
    page.wait_for_function(
        """() => {
          const seen = window.seen.progress, start = seen.findIndex((t) => t.includes("moving"));
          return start >= 0 && seen.slice(start).some((t) => t.includes("reached"));
        }""",
        timeout=15000,
    )


def at_rest(arm, samples: int = 10) -> bool:
    """Whether the last ``samples`` joint states seen over DDS have every joint still."""
    velocities = arm.velocities()
    return len(velocities) >= samples and np.abs(velocities[-samples:]).max() < 1e-3


def test_a_stopped_move_reads_canceled_at_its_percentage_once_the_arm_is_at_rest(page, arm):
    page.select_option("#target", "joints")
    for k, value in enumerate((2.0, 0.5, 0.0, 0.0), start=1):
        page.fill(f"#q{k}", str(value))
    page.fill("#scaling", "0.3")
    record(page, "progress")
    page.click("#simultaneous")
    time.sleep(1.0)
    page.click("#stop")
    arm.states.clear()
    assert arm.ros.spin_until(lambda: at_rest(arm), 5.0), "the arm did not come to rest"
    arm.wait(0.3)
    page.fill("#scaling", "1.0")
    final = page.inner_text("#progress")
    canceled = re.fullmatch(r"simultaneous move canceled at (\d+) %: the arm is at rest", final)
    assert canceled and 0 < int(canceled[1]) < 100, final
    lines = this_move(recorded(page, "progress"))
    first_canceled = next(k for k, line in enumerate(lines) if "canceled" in line)
    # never moving again: the result may come before the page's first state at rest, so the
    # line reads "canceled at N %" until that state, then adds that the arm is at rest
    assert all(final.startswith(line) for line in lines[first_canceled:]), lines
    assert any(re.search(r"moving, \d+ %", line) for line in lines[:first_canceled]), lines
    assert any(line.startswith("simultaneous move: stopping at") for line in lines), lines
    assert percentages(lines) == sorted(percentages(lines)), lines
    assert "moving" not in page.inner_text("#message")


def test_a_finished_move_reads_100_percent_and_never_a_stale_one(page, arm):
    page.select_option("#target", "joints")
    for k, value in enumerate((0.4, 1.0, 0.12, -0.4), start=1):
        page.fill(f"#q{k}", str(value))
    move_to_the_end(page, "simultaneous")
    target = np.array([0.4, 1.0, 0.12, -0.4])
    # the page can read 'reached' before this process has taken the last states
    arm.ros.spin_until(lambda: np.abs(arm.positions()[-1] - target).max() < 2e-3, timeout=2.0)
    np.testing.assert_allclose(arm.positions()[-1], target, atol=2e-3)
    lines = this_move(recorded(page, "progress"))
    assert lines[-1] == "simultaneous move: 100 %, reached the target", lines
    assert all(line.startswith("simultaneous move: 100 %") for line in lines if "reached" in line)
    moving = [line for line in lines if "moving" in line]
    assert moving and max(percentages(moving)) < 100, lines
    assert percentages(lines) == sorted(percentages(lines)), lines


def test_a_linear_move_keeps_the_tool_on_the_straight_line_to_the_pose(page, arm):
    start, _ = forward(MODEL, arm.positions()[-1])
    target = np.array(TARGET[:3])
    direction = (target - start) / np.linalg.norm(target - start)
    enter_pose(page, *TARGET)
    record(page, "progress")
    page.click("#linear")
    tools, deadline = [], time.monotonic() + 15.0
    while not page.inner_text("#progress").startswith("linear move: 100 %"):
        assert time.monotonic() < deadline, recorded(page, "progress")
        tools.append(page.evaluate("window.panel.state.tool"))
        time.sleep(0.02)
    offsets = np.array(tools) - start
    along = offsets @ direction
    off_line = np.linalg.norm(offsets - np.outer(along, direction), axis=1)
    assert along.max() > 0.5 * np.linalg.norm(target - start)  # seen on its way
    assert off_line.max() < 0.5e-3, off_line.max()  # the measured tool, drawn at 30 Hz
    time.sleep(0.3)
    np.testing.assert_allclose(page.evaluate("window.panel.state.tool"), target, atol=1e-4)
    lines = this_move(recorded(page, "progress"))
    assert re.fullmatch(
        r"linear move: 100 %, reached the target, at most \d+\.\d{3} mm off the line", lines[-1]
    ), lines
    to_go = [float(m[1]) for line in lines if (m := re.search(r"([\d.]+) mm to go", line))]
    assert to_go and to_go == sorted(to_go, reverse=True), lines


def test_a_line_the_arm_cannot_follow_shows_where_and_why_and_the_arm_stays(page, arm):
    before = page_joints(page)
    enter_pose(page, -0.7, -0.1, 0.7, 0.0)  # past the base: joint 2 would leave its limits
    page.click("#linear")
    page.wait_for_function("document.getElementById('message').textContent.length > 0")
    message = page.inner_text("#message")
    assert "linear refused: the line passes (" in message and "joint2" in message, message
    seen = watch(page, 0.5)
    np.testing.assert_allclose(seen, np.repeat([before], len(seen), axis=0), atol=1e-9, rtol=0)


def test_an_ik_refusal_stays_under_the_ik_boxes_until_they_change(page, arm):
    record(page, "message")
    enter_pose(page, 2.0, 0.3, 0.6, 0.0)
    page.click("#solve-ik")
    page.wait_for_function("document.getElementById('ik').textContent.includes('beyond')")
    assert "target 2.022 m from the joint-1 axis" in page.inner_text("#ik")
    time.sleep(0.2)
    assert recorded(page, "message") == []  # not written into the move line too
    page.fill("#x", "0.6")
    assert page.inner_text("#ik") == ""  # the old refusal goes with the box that changed
    enter_pose(page, 2.0, 0.3, 0.6, 0.0)
    page.select_option("#target", "pose")
    for count in (1, 2):  # the same refusal twice: each shows anew under the buttons
        page.click("#simultaneous")
        page.wait_for_function(
            "n => window.seen.message.filter((t) => t.includes('beyond')).length >= n", arg=count
        )
    lines = recorded(page, "message")
    refusals = [line for line in lines if "beyond" in line]
    assert lines[-3:] == [refusals[0], "", refusals[1]], lines  # cleared, then said again
    assert re.fullmatch(r"\d\d:\d\d:\d\d move refused: target 2\.022 m .* beyond .*", lines[-1])
    assert page.inner_text("#ik") == ""  # a move's refusal is the move's only


def control_box_layout(page) -> dict[str, dict]:
    return page.evaluate(
        """() => Object.fromEntries(["x", "top", "side"].map((id) => {
          const box = document.getElementById(id).closest(".box").getBoundingClientRect();
          return [id === "x" ? "controls" : id, { x: box.x, y: box.y, width: box.width }];
        }))"""
    )


@pytest.mark.parametrize("width", (1200, 1400, 1600))
def test_a_long_refusal_does_not_move_the_control_box(page, arm, width):
    page.set_viewport_size({"width": width, "height": 1000})
    try:
        page.reload()  # no refusal shown yet
        page.wait_for_function("window.panel.state && window.panel.state.q", timeout=15000)
        before = control_box_layout(page)
        enter_pose(page, 2.0, 0.3, 0.6, 0.0)
        page.click("#solve-ik")
        page.select_option("#target", "pose")
        page.click("#simultaneous")
        page.wait_for_function("document.getElementById('message').textContent.includes('beyond')")
        page.wait_for_function("document.getElementById('ik').textContent.includes('left')")
        assert control_box_layout(page) == before
        if width >= 1400:  # room for the box beside the views: it stays there
            assert before["controls"]["y"] == before["top"]["y"], before
    finally:
        page.set_viewport_size({"width": 1400, "height": 1000})


PLOTS = """() => Object.entries(window.panel.plots).map(([name, plot]) => ({
  name,
  axes: plot.axes.map((axis) => axis.label),
  legend: [...plot.root.querySelectorAll(".u-legend .u-series")].map((row) => ({
    label: row.textContent.trim(),
    marker: getComputedStyle(row.querySelector(".u-marker")).borderColor,
  })),
  series: plot.series.slice(1).map((series, k) => {
    const values = plot.data[k + 1].filter((v) => v !== null);
    const scale = plot.scales[series.scale];
    return { label: series.label, stroke: series._stroke || series.stroke(plot, k + 1),
             low: Math.min(...values), high: Math.max(...values), min: scale.min, max: scale.max };
  }),
}))"""


def test_the_plots_have_labelled_axes_a_legend_and_room_around_the_traces(page, arm):
    page.select_option("#target", "joints")
    for k, value in enumerate((-0.5, 1.5, 0.05, 1.0), start=1):
        page.fill(f"#q{k}", str(value))
    move_to_the_end(page, "simultaneous")
    plots = {plot["name"]: plot for plot in page.evaluate(PLOTS)}
    assert plots["positions"]["axes"] == ["time (s, 0 = now)", "rad", "m"]
    assert plots["velocities"]["axes"] == ["time (s, 0 = now)", "rad/s", "m/s"]
    assert plots["manipulability"]["axes"] == ["time (s, 0 = now)", "m²"]
    joints = [f"joint{k}" for k in range(1, 5)]
    units = {
        "positions": ["rad", "rad", "m", "rad"],
        "velocities": ["rad/s", "rad/s", "m/s", "rad/s"],
    }
    for name, unit in units.items():
        labels = [f"{joint} ({u})" for joint, u in zip(joints, unit, strict=True)]
        assert [s["label"] for s in plots[name]["series"]] == labels
        legend = plots[name]["legend"][-4:]
        assert [row["label"] for row in legend] == labels  # which colour is which joint
        assert len({row["marker"] for row in legend}) == 4
    for plot in plots.values():
        for series in plot["series"][:1] if plot["name"] == "manipulability" else plot["series"]:
            span = series["max"] - series["min"]
            assert series["high"] <= series["max"] - 0.05 * span, (plot["name"], series)
            assert series["low"] >= series["min"] + 0.05 * span, (plot["name"], series)
    velocity = plots["velocities"]["series"][0]
    assert velocity["high"] - velocity["low"] > 0.5  # the move's peak is in the data drawn


def test_views_and_plots_have_names_and_text_and_the_lines_are_live_regions(page, arm):
    arm.wait(1.0)
    canvases = page.evaluate(
        """() => [...document.querySelectorAll("canvas")].map((canvas) => ({
          role: canvas.getAttribute("role"), label: canvas.getAttribute("aria-label"),
          text: document.getElementById(canvas.getAttribute("aria-describedby")).textContent,
        }))"""
    )
    assert len(canvases) == 5, canvases  # two views, three plots
    for canvas in canvases:
        assert canvas["role"] == "img" and canvas["label"], canvas
    q = page_joints(page)
    shown = [f"{value:.4f}".replace("-0.0000", "0.0000") for value in q]
    assert f"joint1 {shown[0]} rad" in page.inner_text("#positions-text")
    assert f"joint3 {shown[2]} m" in page.inner_text("#positions-text")
    assert page.get_by_role("img").count() == 5
    for element_id in ("status", "progress", "ik", "fk", "missing"):
        assert page.get_attribute(f"#{element_id}", "aria-live") == "polite", element_id
    enter_pose(page, 2.0, 0.3, 0.6, 0.0)
    page.select_option("#target", "pose")
    page.click("#sequential")
    alert = page.get_by_role("alert")
    page.wait_for_function("document.getElementById('message').textContent.includes('beyond')")
    assert "beyond the reach" in alert.inner_text()


def test_velocities_never_read_minus_zero(page, arm):
    arm.command_velocity([-0.2, 0.0, 0.0, 0.0], 0.3)  # moved, then braked: tiny residues
    arm.wait(1.0)
    assert "-0.0000" not in page.inner_text("#readout")
    assert page.evaluate("[-1e-9, -0, -4e-5, 4e-5, 0].map(f)") == ["0.0000"] * 5
    assert page.evaluate("f(-5e-4)") == "-0.0005"
