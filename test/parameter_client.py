"""A node's parameters from another process, through its standard parameter services."""

from __future__ import annotations

from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient

from scara_ros.client import spin_until_done


class Parameters:
    """One node's parameters through its parameter services."""

    def __init__(self, ros_client, node_name: str) -> None:
        self.ros = ros_client
        self.client = AsyncParameterClient(ros_client.node, node_name)
        assert self.client.wait_for_services(timeout_sec=10.0), f"no parameters of {node_name}"

    def wait(self, future):
        assert spin_until_done(self.ros.executor, future, 5.0), "no answer"
        return future.result()

    def set(self, name: str, value):
        return self.wait(self.client.set_parameters([Parameter(name, value=value)])).results[0]

    def get(self, name: str):
        return parameter_value_to_python(self.wait(self.client.get_parameters([name])).values[0])

    def dump(self) -> dict:
        """Every parameter and its value, as ``ros2 param dump`` reads them."""
        names = self.wait(self.client.list_parameters()).result.names
        values = self.wait(self.client.get_parameters(names)).values
        return {
            name: plain(parameter_value_to_python(v))
            for name, v in zip(names, values, strict=True)
        }


def plain(value):
    return list(value) if not isinstance(value, str | bool | int | float) else value
