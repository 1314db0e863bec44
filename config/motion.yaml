# Motion limits of the AdeptThree trajectory planner and velocity follower (SI units, REP 103).
# Schema: MOTION_PARAMS in scara_ros/core/motion/limits.py. The speed limits are not repeated
# here: they are joints.max_velocity in config/arm.yaml, and so are the position limits.
# Joint order: joint1 (rad), joint2 (rad), joint3 = d3 (m, down positive), joint4 (rad).
# Floats only (0.0, not 0): ROS 2 types a list with an integer in it differently.
/**:
  ros__parameters:
    motion:
      # rad/s^2, rad/s^2, m/s^2, rad/s^2; assumed AdeptThree-like values (the chapter gives no
      # accelerations): each joint reaches its max_velocity from rest in about 0.25 s (the
      # heavy links 1 and 2), 0.1 s (the light quill) and 0.2 s (the wrist); joint 1 stays
      # below the ~12 rad/s^2 that its effort limit in dynamics.yaml allows at full reach.
      max_acceleration: [10.0, 15.0, 5.0, 30.0]
      # rad/s^3, rad/s^3, m/s^3, rad/s^3; assumed: every joint ramps to its max_acceleration
      # in 0.1 s, a smooth start and stop that does not excite the links; not in the chapter.
      max_jerk: [100.0, 150.0, 50.0, 300.0]
      # rad or m; assumed: a final joint value this close to the target counts as arrived
      # (about 1 mm at the tool at the 1.07 m reach), loose enough for the simulated
      # computed-torque loop to settle, far above float rounding.
      goal_tolerance: 1.0e-3
      # s; assumed: twice the 0.1 s period of a slow (10 Hz) teleoperation publisher, so one
      # lost command does not stop the arm, yet it brakes soon after the commands stop.
      velocity_command_timeout: 0.2
      # s; assumed: the longest motion a goal or trajectory may take; one that needs longer
      # (a very small velocity_scaling, a far-off time_from_start) is refused. An hour is
      # far beyond any cell's cycle; ruckig itself cannot plan beyond 7.6e3 s.
      max_duration: 3600.0
      # s; assumed: after a goal's plan ends, the arm has this long to come within
      # goal_tolerance of the target, else the goal aborts; the computed-torque loop's
      # slowest joint (omega 20 rad/s, critically damped) settles to 1e-3 of a step in 0.5 s.
      settle_time: 1.0
    linear:
      # m/s; assumed: the tool point's speed along a straight line (MoveLinear) at
      # velocity_scaling 1; a pick-and-place cell's "straight down" runs slower than the
      # joints allow. Where the joints would need more than joints.max_velocity or
      # motion.max_acceleration, the whole line is slowed (one time scale), not refused.
      max_speed: 1.0
      # m/s^2; assumed: reaches max_speed from rest in 0.25 s plus the jerk ramps.
      max_acceleration: 4.0
      # m/s^3; assumed: ramps to max_acceleration in 0.1 s, as the joints' motion.max_jerk.
      max_jerk: 40.0
      # rad/s; assumed: the tool's yaw rate along a line at velocity_scaling 1 (yaw moves
      # with the point; its acceleration and jerk are the point's in the same ratio).
      max_yaw_rate: 3.0
      # m; assumed: a line has arrived when the measured tool point is within 0.01 mm of the
      # target (the computed-torque loop with the exact model settles there in ms).
      position_tolerance: 1.0e-5
      # rad; assumed: ... and the measured tool yaw within 1e-4 rad of the target yaw.
      yaw_tolerance: 1.0e-4
