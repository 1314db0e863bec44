"""DDS settings: the Fast DDS profile of the entry points, and isolation for tests and demos."""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path

from rclpy.qos import DurabilityPolicy, QoSProfile

from scara_ros.core.params import ConfigError, config_path

# the last message kept for late subscribers (status topics)
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)

PROFILES_FILE_VAR = "FASTRTPS_DEFAULT_PROFILES_FILE"
# Fast DDS maps domain ids 0..232 to UDP ports; 0 is the common default, so runs avoid it.
_DOMAIN_IDS = range(1, 101)
_held: list[int] = []


PROFILE, FLEET_PROFILE = "fastdds.xml", "fleet_fastdds.xml"  # in config/


def use_scara_profile(name: str = PROFILE) -> None:
    """Point Fast DDS at ``config/<name>`` (quick periodic announcements; the fleet's also
    has writers for many streams) unless the user chose a profile file of their own; one of
    the package's, as :func:`isolate_dds` exports to a run's processes, gives way. Must run
    before the process's first rclpy context."""
    chosen = os.environ.get(PROFILES_FILE_VAR)
    if chosen is None or _is_package_profile(chosen):
        os.environ[PROFILES_FILE_VAR] = str(config_path(name))


def _is_package_profile(path: str) -> bool:
    """Whether ``path`` holds one of the package's profiles, wherever it lies (a test run
    from the source tree exports the tree's to installed entry points)."""
    chosen = Path(path)
    if chosen.name not in (PROFILE, FLEET_PROFILE):
        return False
    try:
        return chosen.read_bytes() == config_path(chosen.name).read_bytes()
    except (OSError, ConfigError):
        return False


def isolate_dds() -> int:
    """Set ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, claim a free ``ROS_DOMAIN_ID``, and
    use the scara_ros Fast DDS profile, as the entry points do.

    The domain is held by an advisory lock until this process exits, so concurrent runs on
    the machine never share a domain. An id already chosen by the caller is kept. Must run
    before any rclpy context is initialised; child processes inherit both variables.
    """
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    use_scara_profile()
    if "ROS_DOMAIN_ID" in os.environ:
        return int(os.environ["ROS_DOMAIN_ID"])
    lock_dir = Path(tempfile.gettempdir())
    for domain_id in _DOMAIN_IDS:
        fd = os.open(lock_dir / f"scara_ros_domain_{domain_id}.lock", os.O_CREAT | os.O_RDWR)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        _held.append(fd)
        os.environ["ROS_DOMAIN_ID"] = str(domain_id)
        return domain_id
    raise RuntimeError(f"every ROS_DOMAIN_ID in {_DOMAIN_IDS} is taken by another run")
