"""tf2_msgs, whichever is installed, is wire-identical to upstream tf2_msgs (Jazzy).

The type hash (REP 2011) of the generated TFMessage must equal upstream's: Foxglove, tf2 and
every subscriber on a Jazzy install match /tf by it. Upstream's hash is the one a Jazzy
``static_transform_publisher`` announces in rmw_zenoh's liveliness tokens (quoted in
ZettaScaleLabs/zenoh-ros-examples, rmw_zenoh/); it hashes the field names and types only,
so it holds for every tf2_msgs release since Iron.
"""

from __future__ import annotations

import pytest
from installed import generated_type_hashes
from tf2_msgs.msg import TFMessage

pytestmark = pytest.mark.ros

UPSTREAM_TFMESSAGE = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"


def test_generated_type_hash_equals_upstream():
    hashes = generated_type_hashes("tf2_msgs", "msg/TFMessage")
    assert hashes["tf2_msgs/msg/TFMessage"] == UPSTREAM_TFMESSAGE


def test_the_hash_on_the_wire_is_upstreams(ros_client):
    topic = "/scara_test/tf"
    ros_client.node.create_publisher(TFMessage, topic, 1)
    (info,) = ros_client.node.get_publishers_info_by_topic(topic)
    assert str(info.topic_type_hash) == UPSTREAM_TFMESSAGE
