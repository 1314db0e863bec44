"""control_msgs, whichever is installed, is wire-identical to upstream control_msgs 5.x.

The type hashes (REP 2011, what ``ros2 topic info -v`` shows) of the generated definitions
must equal those of upstream Jazzy control_msgs; a subscriber checks one of them on the wire.
"""

from __future__ import annotations

import pytest
from control_msgs.msg import JointTrajectoryControllerState
from installed import generated_type_hashes

pytestmark = pytest.mark.ros

UPSTREAM = {
    "action/FollowJointTrajectory": {
        "FollowJointTrajectory": (
            "738ebcb7a2d7cfa42f9f1001cc99ce3a4383d1cfe508015d9be8485e4b1c66f6"
        ),
        "FollowJointTrajectory_Goal": (
            "8a9060704b269608f5a340934cc26e66869dd14bdac29e2e7fd9ec8b9882d205"
        ),
        "FollowJointTrajectory_Result": (
            "8002e99ed2c14c6faa522f2a93c26d744c5982f254f9e98ff9c6f19789bdb220"
        ),
        "FollowJointTrajectory_Feedback": (
            "3fd0aaecf71725121ae1ff7f01098a5e0da581e672be18a6b2c286cb43d96b49"
        ),
    },
    "msg/JointTolerance": {
        "JointTolerance": "c254f9cece0f3b733017b6990fd46d1326e25242d6b8844398c97d9a88e7d648"
    },
    "msg/JointComponentTolerance": {
        "JointComponentTolerance": (
            "739ea7566931944d33830fa10f1bf5e7a7fbdc3172bce7a7eaac642bd6e3ffa4"
        )
    },
    "msg/JointTrajectoryControllerState": {
        "JointTrajectoryControllerState": (
            "51d8dd89cc624cbe9daaeeb4d80d6de9b86168ffdc3be41fefc0953e3c26e480"
        )
    },
    "srv/QueryTrajectoryState": {
        "QueryTrajectoryState": "4a0935dffef18bc5b9e101c9d03d84e681ecd4cebd724b8f11fde008751a325a"
    },
    "msg/JointJog": {
        "JointJog": "ba249455a20f70168a1acb7bf43b776b72ff1f7eb5fc4cfea443f749e963c6e7"
    },
}


@pytest.mark.parametrize("interface", sorted(UPSTREAM))
def test_generated_type_hashes_equal_upstream(interface):
    hashes = generated_type_hashes("control_msgs", interface)
    kind = interface.split("/")[0]
    for name, upstream in UPSTREAM[interface].items():
        assert hashes[f"control_msgs/{kind}/{name}"] == f"RIHS01_{upstream}"


def test_the_hash_on_the_wire_is_upstreams(ros_client):
    topic = "/scara_test/controller_state"
    ros_client.node.create_publisher(JointTrajectoryControllerState, topic, 1)
    (info,) = ros_client.node.get_publishers_info_by_topic(topic)
    expected = UPSTREAM["msg/JointTrajectoryControllerState"]["JointTrajectoryControllerState"]
    assert str(info.topic_type_hash) == f"RIHS01_{expected}"
