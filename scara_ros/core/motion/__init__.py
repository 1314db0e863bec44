"""Layer motion: limits, ruckig plans, the velocity follower, trajectories and the motion
reference (no ROS; imports arm and the foundation, never physics)."""
