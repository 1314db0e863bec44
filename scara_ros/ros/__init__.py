"""Adapters the entry points share: ROS parameters, executors, conversions of messages,
the arm's ROS interfaces (never imports scara_ros.nodes)."""
