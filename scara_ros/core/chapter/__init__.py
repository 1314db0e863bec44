"""The chapter's own models, apart from the simulator's (no ROS; imports the foundation)."""
