"""DDS security: the keystore `scara_keystore` makes, and enforcement with it.

Enforcement needs a Fast DDS built with its security plugins. Where the Fast DDS at hand has
none (the PyPI wheels), nodes asked to enforce security must refuse to start with a message,
and the enforcement test is skipped saying so; on a ROS 2 install whose Fast DDS has them it
runs.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import BIN, NodeProcess

from scara_ros.keystore import CAS, ENCLAVES

pytestmark = pytest.mark.ros

NO_SECURITY_LIBRARIES = "doesn't have the security libraries"
DISCOVERY = "15"  # s: --timeout of the authorised clients
REFUSED = "3"  # s: --timeout of the unauthorised ones, which must never get through
NODE_ENCLAVES = {
    "scara_ik_service": "/scara_ros/ik_service",
    "scara_jacobian": "/scara_ros/jacobian",
    "scara_joint_simulator": "/scara_ros/joint_simulator",
}


def make_keystore(path: Path) -> Path:
    result = subprocess.run(
        [str(BIN / "scara_keystore"), str(path)], capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr
    return path


@pytest.fixture(scope="module")
def keystore(tmp_path_factory) -> Path:
    return make_keystore(tmp_path_factory.mktemp("security") / "keystore")


def openssl(*args: str | Path) -> subprocess.CompletedProcess:
    return subprocess.run(["openssl", *map(str, args)], capture_output=True, text=True)


def secure_env(keystore: Path | None, enclave: str | None = None) -> dict[str, str]:
    """This run's environment with enforced security; without a keystore, security off."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("ROS_SECURITY")}
    if keystore is not None:
        env |= {
            "ROS_SECURITY_ENABLE": "true",
            "ROS_SECURITY_STRATEGY": "Enforce",
            "ROS_SECURITY_KEYSTORE": str(keystore),
        }
    if enclave is not None:
        env["ROS_SECURITY_ENCLAVE_OVERRIDE"] = enclave
    return env


@pytest.mark.parametrize("enclave", ENCLAVES)
def test_every_enclave_holds_credentials_ros_2_accepts(keystore, enclave):
    folder = keystore / "enclaves" / enclave.strip("/")
    expected = {"cert.pem", "key.pem", "governance.p7s", "permissions.p7s", "permissions.xml"}
    assert expected | {f"{ca}.cert.pem" for ca in CAS} <= {p.name for p in folder.iterdir()}
    identity = openssl("verify", "-CAfile", folder / "identity_ca.cert.pem", folder / "cert.pem")
    assert identity.returncode == 0, identity.stderr
    for signed in ("permissions.p7s", "governance.p7s"):
        check = ["smime", "-verify", "-in", folder / signed, "-CAfile"]
        verified = openssl(*check, folder / "permissions_ca.cert.pem", "-out", "/dev/null")
        assert verified.returncode == 0, f"{signed}: {verified.stderr}"
        forged = openssl(*check, folder / "identity_ca.cert.pem", "-out", "/dev/null")
        assert forged.returncode != 0, f"{signed} verifies against the wrong CA"
    subject = openssl(
        "x509", "-in", folder / "cert.pem", "-noout", "-subject", "-nameopt", "RFC2253"
    )
    assert subject.stdout.strip() == f"subject=CN={enclave}"
    assert f"<subject_name>CN={enclave}</subject_name>" in (folder / "permissions.xml").read_text()
    assert (folder / "key.pem").stat().st_mode & 0o077 == 0  # private key readable by owner only


def test_a_second_keystore_has_other_cas(keystore, tmp_path):
    other = make_keystore(tmp_path / "other")
    foreign = other / "enclaves" / "scara_ros" / "cli" / "cert.pem"
    ca = keystore / "public" / "identity_ca.cert.pem"
    assert openssl("verify", "-CAfile", ca, foreign).returncode != 0


def test_enforce_without_the_enclave_stops_the_node_with_a_message(keystore):
    env = secure_env(keystore, "/scara_ros/no_such_enclave")
    node = subprocess.run(
        [str(BIN / "scara_ik_service")], capture_output=True, text=True, env=env, timeout=30
    )
    assert node.returncode != 0
    assert "scara_ik_service: cannot start:" in node.stderr and "Traceback" not in node.stderr


def fast_dds_has_security(keystore: Path) -> tuple[bool, str]:
    env = secure_env(keystore, "/scara_ros/cli")
    probe = "import rclpy; rclpy.init(); rclpy.create_node('scara_security_probe')"
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=env)
    return result.returncode == 0, result.stderr


def scara(env: dict[str, str], *args: str) -> subprocess.CompletedProcess:
    command = [sys.executable, "-m", "scara_ros.cli", *args]
    return subprocess.run(command, capture_output=True, text=True, env=env, timeout=60)


def test_only_credentialed_participants_get_in(keystore, tmp_path):
    supported, reason = fast_dds_has_security(keystore)
    if not supported:
        assert NO_SECURITY_LIBRARIES in reason, reason
        pytest.skip("this Fast DDS was built without its security plugins (-DSECURITY=OFF)")
    nodes = [NodeProcess(name, env=secure_env(keystore, e)) for name, e in NODE_ENCLAVES.items()]
    try:
        authorised = secure_env(keystore, "/scara_ros/cli")
        ik = scara(authorised, "ik", "0.5", "0.3", "0.5", "--json", "--timeout", DISCOVERY)
        assert ik.returncode == 0, ik.stderr
        assert len(json.loads(ik.stdout)["positions"]) == 4
        goal = ["move", "--joints", "0.3", "0.8", "0.1", "0.2", "--timeout", DISCOVERY]
        move = scara(authorised, *goal)
        assert move.returncode == 0, move.stderr
        assert scara(authorised, "state", "--once", "--timeout", DISCOVERY).returncode == 0

        other = make_keystore(tmp_path / "foreign")
        for outsider in (secure_env(None), secure_env(other, "/scara_ros/cli")):
            assert scara(outsider, "ik", "0.5", "0.3", "0.5", "--timeout", REFUSED).returncode
            goal = ["move", "--joints", "0.1", "0.5", "0.0", "0.0", "--timeout", REFUSED]
            assert scara(outsider, *goal).returncode
            assert scara(outsider, "state", "--once", "--timeout", REFUSED).returncode
    finally:
        for node in nodes:
            node.stop()
