"""scara/set_payload on the simulators as processes, over Fast DDS: the arm, its description,
its status and the controller's model change with the payload."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from conftest import start_node
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Vector3
from parameter_client import Parameters
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
from test_cli import scara

from scara_interfaces.srv import SetPayload
from scara_ros.core.params import config_path, load_params_file
from scara_ros.dds import LATCHED

pytestmark = pytest.mark.ros

DYNAMICS = load_params_file(config_path("dynamics.yaml"))
GRAVITY = DYNAMICS["dynamics.gravity"]
INITIAL = load_params_file(config_path("simulator.yaml"))["initial_positions"]
MASS, COM, INERTIA = 2.0, (0.15, -0.05, 0.04), 0.01  # kg, m in the tool frame, kg m^2
FLEET = ["cell/left", "cell/right"]


@pytest.fixture(scope="module")
def simulator():
    yield from start_node("scara_joint_simulator")


@pytest.fixture(scope="module")
def fleet():
    yield from start_node(
        "scara_fleet_simulator", "--ros-args", "-p", f"arms:=[{', '.join(FLEET)}]"
    )


class Watched:
    """One arm's joint states, latest description and status, seen by this process."""

    def __init__(self, ros_client, namespace: str = "", timeout: float = 20.0) -> None:
        self.ros, self.namespace, node = ros_client, namespace, ros_client.node
        self.states: list[JointState] = []
        self.descriptions: list[str] = []
        self.statuses: list[DiagnosticStatus] = []
        node.create_subscription(JointState, f"{namespace}/joint_states", self.states.append, 500)
        node.create_subscription(
            String,
            f"{namespace}/robot_description",
            lambda m: self.descriptions.append(m.data),
            LATCHED,
        )
        node.create_subscription(
            DiagnosticStatus, f"{namespace}/scara/simulator_status", self.statuses.append, LATCHED
        )
        assert ros_client.spin_until(lambda: self.states and self.descriptions, timeout)

    def set_payload(self, mass: float, com=(0.0, 0.0, 0.0), inertia: float = 0.0):
        request = SetPayload.Request(
            mass=mass, center_of_mass=Vector3(x=com[0], y=com[1], z=com[2]), inertia=inertia
        )
        return self.ros.call(SetPayload, f"{self.namespace}/scara/set_payload", request)

    def reset(self) -> None:
        assert self.ros.call(Trigger, f"{self.namespace}/scara/reset", Trigger.Request()).success
        self.wait(0.3)

    def wait(self, seconds: float) -> None:
        self.ros.spin_until(lambda: False, timeout=seconds)

    def collect(self, seconds: float) -> list[JointState]:
        start = len(self.states)
        self.wait(seconds)
        return self.states[start:]

    def status_values(self) -> dict[str, str]:
        return {item.key: item.value for item in self.statuses[-1].values}

    def described_payload(self):
        """The payload link's inertial in the latest robot_description, or None."""
        for link in ET.fromstring(self.descriptions[-1]).iter("link"):
            if link.get("name") == "payload":
                inertial = link.find("inertial")
                xyz = [float(v) for v in inertial.find("origin").get("xyz").split()]
                izz = float(inertial.find("inertia").get("izz"))
                return float(inertial.find("mass").get("value")), xyz, izz
        return None


@pytest.fixture(scope="module")
def arm(ros_client, simulator) -> Watched:
    return Watched(ros_client)


@pytest.fixture(autouse=True)
def released(arm):
    arm.reset()  # a reset releases any payload
    yield


def test_a_payload_loads_joint_3_at_once_and_the_arm_holds_still(arm):
    before = arm.collect(0.3)
    answer = arm.set_payload(MASS, COM, INERTIA)
    assert answer.success and "carrying 2 kg" in answer.message, answer.message
    after = arm.collect(0.5)
    held, loaded = before[-1].effort[2], after[-1].effort[2]
    assert loaded - held == pytest.approx(-MASS * GRAVITY, abs=1e-6)
    # at once, as a grasp: each state shows the old load or the new one, nothing between
    for state in before + after:
        assert min(abs(state.effort[2] - held), abs(state.effort[2] - loaded)) < 1e-6
    # the law knows it (control.payload_model: known): the arm does not move
    np.testing.assert_allclose(after[-1].position, INITIAL, atol=1e-9)


def test_the_description_is_published_again_with_the_payload_and_agrees(arm):
    assert arm.described_payload() is None
    assert arm.set_payload(MASS, COM, INERTIA).success
    assert arm.ros.spin_until(lambda: arm.described_payload() is not None, 5.0)
    mass, xyz, izz = arm.described_payload()
    assert mass == MASS and xyz == list(COM) and izz == INERTIA
    # the published description's gravity load is the load the arm's drives carry
    rigid = pin.buildModelFromXML(arm.descriptions[-1])
    rigid.gravity.linear = GRAVITY * np.array(DYNAMICS["dynamics.gravity_direction"])
    state = arm.collect(0.3)[-1]
    load = pin.computeGeneralizedGravity(rigid, rigid.createData(), np.array(state.position))
    np.testing.assert_allclose(state.effort, load, atol=1e-6)
    assert arm.set_payload(0.0).success  # released: the description has no payload again
    assert arm.ros.spin_until(lambda: arm.described_payload() is None, 5.0)


def test_the_status_shows_the_payload(arm):
    assert arm.set_payload(MASS, COM, INERTIA).success
    assert arm.ros.spin_until(lambda: arm.status_values()["payload_mass"] == "2", 5.0)
    values = arm.status_values()
    assert values["payload_center_of_mass"] == "0.15 -0.05 0.04"
    assert values["payload_inertia"] == "0.01" and values["payload_model"] == "known"
    arm.reset()
    assert arm.ros.spin_until(lambda: arm.status_values()["payload_mass"] == "0", 5.0)


@pytest.mark.parametrize(
    ("payload", "message"),
    [
        ((30.0, COM, 0.0), "mass = 30 kg is above payload.max_mass = 25 kg"),
        ((1.0, (0.5, 0.0, 0.0), 0.0), "beyond payload.max_offset = 0.3 m"),
        ((1.0, COM, float("nan")), "inertia = nan kg m^2 must be finite"),
        ((-2.0, COM, 0.0), "mass = -2 kg must not be negative"),
    ],
)
def test_a_bad_payload_is_refused_naming_the_field_and_the_bound(arm, payload, message):
    held = arm.collect(0.2)[-1].effort[2]
    answer = arm.set_payload(*payload)
    assert not answer.success and message in answer.message, answer.message
    assert arm.collect(0.2)[-1].effort[2] == pytest.approx(held, abs=1e-9)
    assert arm.status_values()["payload_mass"] == "0"


def test_the_cli_attaches_and_refuses_a_payload(arm):
    held = arm.collect(0.2)[-1].effort[2]
    attached = scara("payload", "2", "--com", "0.15", "-0.05", "0.04", "--inertia", "0.01")
    assert attached.returncode == 0, attached.stderr
    assert "carrying 2 kg at (0.15, -0.05, 0.04) m" in attached.stdout
    loaded = held - MASS * GRAVITY  # N on joint 3; waited for: the states may come late
    assert arm.ros.spin_until(lambda: abs(arm.states[-1].effort[2] - loaded) < 1e-6, 5.0)
    refused = scara("payload", "30")
    assert refused.returncode == 1 and "payload.max_mass = 25 kg" in refused.stderr


def test_the_payload_model_is_applied_live(arm, ros_client):
    parameters = Parameters(ros_client, "/scara_joint_simulator")
    refused = parameters.set("control.payload_model", "exact")
    assert not refused.successful and "known, nominal" in refused.reason
    try:
        assert parameters.set("control.payload_model", "nominal").successful
        assert arm.set_payload(MASS, COM, INERTIA).success
        sagged = arm.collect(1.5)[-1]
        # the law does not know the payload: no integral action, the quill sags by
        # m g / (m3 omega3^2), m3 the nominal moving mass
        quill = DYNAMICS["dynamics.quill_mass"] + DYNAMICS["dynamics.payload_mass"]
        omega = DYNAMICS["control.natural_frequency"][2]
        sag = MASS * GRAVITY / (quill * omega**2)
        assert sagged.position[2] - INITIAL[2] == pytest.approx(sag, rel=1e-3)
        assert arm.status_values()["payload_model"] == "nominal"
        assert parameters.set("control.payload_model", "known").successful
        np.testing.assert_allclose(arm.collect(1.5)[-1].position, INITIAL, atol=1e-6)
    finally:
        parameters.set("control.payload_model", "known")


def test_a_fleet_arm_carries_a_payload_of_its_own(ros_client, fleet):
    # the fleet compiles its loop at start: tens of seconds on a loaded machine
    left, right = (Watched(ros_client, f"/{name}", timeout=90.0) for name in FLEET)
    held_left, held_right = (watched.collect(0.3)[-1].effort[2] for watched in (left, right))
    assert right.set_payload(MASS, COM, INERTIA).success
    assert ros_client.spin_until(lambda: right.described_payload() is not None, 5.0)
    assert right.collect(0.3)[-1].effort[2] - held_right == pytest.approx(
        -MASS * GRAVITY, abs=1e-6
    )
    assert left.collect(0.1)[-1].effort[2] == pytest.approx(held_left, abs=1e-9)
    assert left.described_payload() is None
    assert ros_client.spin_until(lambda: right.status_values()["payload_mass"] == "2", 5.0)
    assert left.status_values()["payload_mass"] == "0"
    refused = right.set_payload(26.0)
    assert not refused.success and "payload.max_mass = 25 kg" in refused.message
