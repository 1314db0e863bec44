# MoveIt's simple controller manager (moveit_simple_controller_manager) driving the
# simulated AdeptThree through the simulator's trajectory controller: load it as the
# moveit_controllers file of a MoveIt config. A namespaced arm (-r __ns:=/arm1) needs the
# namespace in the name: arm1/scara_arm_controller.
moveit_controller_manager: moveit_simple_controller_manager/MoveItSimpleControllerManager
moveit_simple_controller_manager:
  controller_names:
    - scara_arm_controller
  scara_arm_controller:
    type: FollowJointTrajectory
    action_ns: follow_joint_trajectory
    default: true
    joints:
      - joint1
      - joint2
      - joint3
      - joint4
trajectory_execution:
  # the simulator follows a trajectory's timing: MoveIt's defaults allow for the goal time
  allowed_execution_duration_scaling: 1.2
  allowed_goal_duration_margin: 0.5
  allowed_start_tolerance: 0.01
