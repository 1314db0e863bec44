"""Layer arm: the AdeptThree geometry, joint limits and kinematics (no ROS; imports only
the foundation)."""
