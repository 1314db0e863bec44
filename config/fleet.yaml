# Settings of scara_fleet_simulator beyond the single simulator's (which it reads too).
/**:
  ros__parameters:
    # Namespaces of the arms, relative to the node's: each gets joint_states, the motion
    # actions, the trajectory controller, reset, pause and status under it. Two by default;
    # e.g. --ros-args -p "arms:=[cell1/arm1, cell1/arm2, cell2/arm1]".
    arms: [arm1, arm2]
    # Optional per arm, rad, rad, m, rad (slashes of the namespace as dots), e.g.
    # initial_positions_of.cell1.arm2: [0.5, 0.5, 0.0, 0.0]; an arm without one starts at
    # initial_positions.
