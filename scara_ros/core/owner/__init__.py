"""Layer owner: the one owner of an arm or a fleet, where physics and motion meet (no ROS)."""
