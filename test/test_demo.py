"""`make demo --short` end to end: exit status, summary, figure, MCAP recording (the arm in 3D
too), no leftovers."""

from __future__ import annotations

import re
import struct
import subprocess
import sys
from functools import reduce
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from scara_ros.core.arm.frames import (
    joint_transforms,
    moving_joints,
    robot_chain,
    transform_matrix,
)
from scara_ros.core.arm.kinematics import forward_transform
from scara_ros.core.arm.model import load_model
from scara_ros.core.urdf import installed_urdf
from scara_ros.demo import PATH_TOLERANCE, cycle
from scara_ros.processes import NODES
from scara_ros.recording import message_definition

pytestmark = pytest.mark.ros

DEMO_TIMEOUT_SEC = 60.0
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
MODEL = load_model()


@pytest.fixture(scope="module")
def demo(tmp_path_factory) -> tuple[subprocess.CompletedProcess, Path]:
    """Run the short demo once (DDS isolated by conftest; the children inherit it)."""
    out = tmp_path_factory.mktemp("demo")
    run = subprocess.run(
        [sys.executable, "-m", "scara_ros.demo", "--short", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=DEMO_TIMEOUT_SEC,
    )
    return run, out


def test_demo_exits_cleanly(demo):
    run, _ = demo
    assert run.returncode == 0, run.stdout + run.stderr


def test_summary_lists_every_step_as_successful(demo):
    run, _ = demo
    steps = cycle(short=True)
    lines = run.stdout.splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith("---")) + 1
    rows = lines[first : first + len(steps)]
    assert lines[first + len(steps)].startswith("peak:"), run.stdout
    for row, step in zip(rows, steps, strict=True):
        assert step.name in row and row.endswith("yes"), row
    assert f"{len(steps)} of {len(steps)} steps succeeded" in run.stdout


def test_each_line_row_gives_both_distances_from_the_line_and_a_payload_row_none(demo):
    run, _ = demo
    steps = cycle(short=True)
    assert {"move_linear", "set_payload"} <= {step.kind for step in steps}
    lines = run.stdout.splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith("---")) + 1
    for row, step in zip(lines[first : first + len(steps)], steps, strict=True):
        numbers = [float(n) for n in re.findall(r"-?\d+\.\d+", row.split(step.label, 1)[1])]
        if step.kind == "set_payload":
            assert len(numbers) == 8, row  # target, errors, time, manipulability: no line
        elif step.kind == "move_linear":
            peak, measured = numbers[-3:-1]  # the simulator's and the demo's, mm
            assert 0.0 <= peak < PATH_TOLERANCE * 1e3 and 0.0 <= measured < PATH_TOLERANCE * 1e3


def test_figure_is_a_png_of_sensible_size(demo):
    _, out = demo
    data = (out / "demo.png").read_bytes()
    assert data.startswith(PNG_SIGNATURE)
    width, height = struct.unpack(">II", data[16:24])  # IHDR: width, height in pixels
    assert 800 <= width <= 4000 and 300 <= height <= 2000
    assert len(data) > 20_000


def test_recording_holds_decodable_joint_states(demo):
    _, out = demo
    with (out / "demo.mcap").open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        channels = {c.topic: c for c in summary.channels.values()}
        for topic in ("/joint_states", "/scara/ee_pose", "/scara/ee_twist"):
            assert summary.statistics.channel_message_counts[channels[topic].id] > 0, topic
        schema = summary.schemas[channels["/joint_states"].schema_id]
        assert (schema.name, schema.encoding) == ("sensor_msgs/msg/JointState", "ros2msg")
        assert b"MSG: std_msgs/Header" in schema.data
        decoded = list(reader.iter_decoded_messages(topics=["/joint_states"]))
    assert len(decoded) > 100
    _, channel, message, by_schema = decoded[-1]
    assert channel.message_encoding == "cdr"
    by_rclpy = deserialize_message(message.data, JointState)
    assert list(by_rclpy.name) == list(by_schema.name) == ["joint1", "joint2", "joint3", "joint4"]
    assert list(by_rclpy.position) == pytest.approx(list(by_schema.position))


def decoded(out: Path, topic: str) -> list:
    """The messages of ``topic`` in the demo's recording, decoded by their schemas."""
    with (out / "demo.mcap").open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return [message for *_, message in reader.iter_decoded_messages(topics=[topic])]


def test_recording_has_what_foxgloves_3d_panel_draws_the_arm_from(demo):
    _, out = demo
    with (out / "demo.mcap").open("rb") as stream:
        summary = make_reader(stream).get_summary()
    channels = {c.topic: c for c in summary.channels.values()}
    expected = {
        "/tf": "tf2_msgs/msg/TFMessage",
        "/tf_static": "tf2_msgs/msg/TFMessage",
        "/robot_description": "std_msgs/msg/String",
    }
    for topic, type_name in expected.items():
        schema = summary.schemas[channels[topic].schema_id]
        assert (schema.name, schema.encoding) == (type_name, "ros2msg"), topic
        assert schema.data.decode() == message_definition(type_name), topic
        assert channels[topic].message_encoding == "cdr"
    counts = summary.statistics.channel_message_counts
    assert counts[channels["/tf_static"].id] == 1
    descriptions = [message.data for message in decoded(out, "/robot_description")]
    assert descriptions[0] == installed_urdf()  # then again with the part gripped
    assert len(descriptions) == 2 and '<link name="payload">' in descriptions[1]


def test_recorded_tf_is_each_joint_states_links_and_with_tf_static_the_tool_pose(demo):
    _, out = demo
    (static,) = decoded(out, "/tf_static")
    assert [(t.header.frame_id, t.child_frame_id) for t in static.transforms] == [
        ("link4", "tool0")
    ]
    states = {stamp_ns(m.header): m.position for m in decoded(out, "/joint_states")}
    transforms = decoded(out, "/tf")
    assert len(transforms) >= len(states) - 20  # one per joint state, from the first ones on
    moving = moving_joints(robot_chain(MODEL))
    tool_offset = transform_matrix(*transform_values(static))[0]
    for message in transforms:
        q = states[stamp_ns(message.transforms[0].header)]
        frames = [(t.header.frame_id, t.child_frame_id) for t in message.transforms]
        assert frames == [(j.parent, j.child) for j in moving]
        translations, quaternions = transform_values(message)
        expected_translations, expected_quaternions = joint_transforms(moving, q)
        np.testing.assert_allclose(translations, expected_translations, atol=1e-12)
        np.testing.assert_allclose(quaternions, expected_quaternions, atol=1e-12)
    last = transforms[-1]
    links = transform_matrix(*transform_values(last))
    tool = reduce(np.matmul, [*links, tool_offset])
    q = states[stamp_ns(last.transforms[0].header)]
    np.testing.assert_allclose(tool, forward_transform(MODEL, q), atol=1e-12)


def stamp_ns(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def transform_values(message) -> tuple[np.ndarray, np.ndarray]:
    """Translations (F, 3) and quaternions (F, 4) of a decoded TFMessage's transforms."""
    rows = [t.transform for t in message.transforms]
    translations = [[r.translation.x, r.translation.y, r.translation.z] for r in rows]
    quaternions = [[r.rotation.x, r.rotation.y, r.rotation.z, r.rotation.w] for r in rows]
    return np.array(translations), np.array(quaternions)


def test_no_demo_child_is_left(demo):
    run, _ = demo
    pids = [int(pid) for pid in re.findall(r"\(pid (\d+)\)", run.stdout)]
    assert len(pids) == len(NODES), run.stdout
    for pid in pids:
        command = command_line(pid)
        assert not any(name in command for name in NODES), f"pid {pid} is still running"


def command_line(pid: int) -> str:
    """The command line of process ``pid``, empty when there is no such process."""
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
    except OSError:
        return ""


def test_message_definition_appends_each_dependency_once_under_a_separator():
    text = message_definition("geometry_msgs/msg/TwistStamped")
    headers = re.findall(r"^MSG: (\S+)$", text, re.MULTILINE)
    assert headers == [
        "std_msgs/Header",
        "geometry_msgs/Twist",
        "builtin_interfaces/Time",
        "geometry_msgs/Vector3",
    ]
    assert text.count(f"{'=' * 80}\nMSG: ") == len(headers)
