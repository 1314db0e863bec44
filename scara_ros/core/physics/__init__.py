"""Layer physics: rigid-body dynamics, integrators, the computed-torque loop and the
simulations of one arm and of a fleet (no ROS; imports arm and the foundation, never motion)."""
