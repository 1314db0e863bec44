# The simulator's trajectory controller, named and configured as ros2_control's
# joint_trajectory_controller (JTC) is. Schema: CONTROLLER_PARAMS in
# scara_ros/core/motion/joint_trajectory.py. Joint order: joint1 (rad), joint2 (rad),
# joint3 = d3 (m, down positive), joint4 (rad).
/**:
  ros__parameters:
    # its action <name>/follow_joint_trajectory and topics <name>/joint_trajectory,
    # <name>/controller_state, service <name>/query_state (relative: the namespace moves them)
    controller_name: scara_arm_controller
    # JTC's default: a goal must name every joint
    allow_partial_joints_goal: false
    # Hz; JTC's default feedback rate
    action_monitor_rate: 20.0
    # Hz; JTC's default controller_state rate
    state_publish_rate: 50.0
    constraints:
      # s; assumed: after a trajectory's end the arm has 1 s to come within the goal
      # tolerances (as motion.settle_time); JTC's own default 0 would wait for ever
      goal_time: 1.0
      # rad/s or m/s; JTC's default: slower than this at the end counts as stopped
      stopped_velocity_tolerance: 0.01
      # rad or m; path tolerances 0 (JTC's default: unchecked) unless a goal sets them;
      # goal tolerances assumed 0.01 rad (about 1 cm at the 1.07 m reach) and 1 mm for d3
      joint1: {trajectory: 0.0, goal: 0.01}
      joint2: {trajectory: 0.0, goal: 0.01}
      joint3: {trajectory: 0.0, goal: 0.001}
      joint4: {trajectory: 0.0, goal: 0.01}
