"""The Fast DDS profiles the entry points load (config/fastdds.xml, the fleet's
config/fleet_fastdds.xml, which repeats the first's participant: Fast DDS profiles include
no other file) are ones Fast DDS accepts: it ignores, with an error on the console, a
profile it cannot parse. A profile of the user's is kept."""

from __future__ import annotations

import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from scara_ros.core.params import config_path
from scara_ros.dds import FLEET_PROFILE, PROFILE, PROFILES_FILE_VAR, use_scara_profile

pytestmark = pytest.mark.ros

PUBLISH_ONCE = """
import rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("profile_check")
node.create_publisher(String, "profile_check", 10).publish(String(data="x"))
node.destroy_node()
rclpy.shutdown()
"""


def fast_dds_console(profile: Path) -> str:
    """What a process that creates a node and a writer under ``profile`` prints."""
    env = dict(os.environ, FASTRTPS_DEFAULT_PROFILES_FILE=str(profile))
    run = subprocess.run(
        [sys.executable, "-c", PUBLISH_ONCE], env=env, capture_output=True, text=True, timeout=60
    )
    assert run.returncode == 0, run.stderr
    return run.stdout + run.stderr


@pytest.mark.parametrize("name", [PROFILE, FLEET_PROFILE])
def test_fast_dds_loads_the_shipped_profile_without_an_error(name: str) -> None:
    assert "Error" not in fast_dds_console(config_path(name))


@pytest.mark.parametrize("name", [PROFILE, FLEET_PROFILE])
def test_the_shipped_profile_leaves_discovery_to_the_environment(name: str) -> None:
    """Fast DDS makes a participant a client of the discovery server ROS_DISCOVERY_SERVER
    names only while its profile keeps the simple protocol (test_discovery_server.py runs
    the nodes so, across hosts that block multicast)."""
    root = ET.parse(config_path(name)).getroot()
    protocols = [element.text.strip() for element in root.findall(".//{*}discoveryProtocol")]
    assert protocols in ([], ["SIMPLE"])


def test_the_fleet_profile_has_the_participant_of_the_entry_points() -> None:
    """... but for the scheduling of its sending threads (it publishes asynchronously)."""

    def participant(name: str) -> bytes:
        element = ET.parse(config_path(name)).getroot().find(".//{*}participant")
        rtps = element.find("{*}rtps")
        for sender in rtps.findall("{*}builtin_controllers_sender_thread"):
            rtps.remove(sender)
        return ET.canonicalize(ET.tostring(element), strip_text=True).encode()

    assert participant(FLEET_PROFILE) == participant(PROFILE)
    assert "builtin_controllers_sender_thread" in config_path(FLEET_PROFILE).read_text()


def test_a_misspelt_qos_element_is_reported(tmp_path: Path) -> None:
    text = config_path(FLEET_PROFILE).read_text()
    assert "disable_heartbeat_piggyback" in text
    misspelt = tmp_path / "fastdds.xml"
    misspelt.write_text(text.replace("disable_heartbeat_piggyback", "disable_heartbeat_piggybak"))
    console = fast_dds_console(misspelt)
    assert "XMLPARSER" in console and "disable_heartbeat_piggybak" in console


def test_the_fleet_profile_replaces_the_packages_own_but_not_the_users(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv(PROFILES_FILE_VAR, str(config_path(PROFILE)))  # as isolate_dds sets
    use_scara_profile(FLEET_PROFILE)
    assert os.environ[PROFILES_FILE_VAR] == str(config_path(FLEET_PROFILE))
    elsewhere = tmp_path / PROFILE  # the package's, from another tree or install
    elsewhere.write_bytes(config_path(PROFILE).read_bytes())
    monkeypatch.setenv(PROFILES_FILE_VAR, str(elsewhere))
    use_scara_profile(FLEET_PROFILE)
    assert os.environ[PROFILES_FILE_VAR] == str(config_path(FLEET_PROFILE))
    for own in (tmp_path / "mine.xml", tmp_path / "own" / PROFILE):
        own.parent.mkdir(exist_ok=True)
        own.write_text(config_path(PROFILE).read_text().replace("500000000", "250000000"))
        monkeypatch.setenv(PROFILES_FILE_VAR, str(own))
        use_scara_profile(FLEET_PROFILE)
        assert os.environ[PROFILES_FILE_VAR] == str(own)
