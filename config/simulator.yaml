# Settings of scara_joint_simulator (SI units). The arm's dynamics are in dynamics.yaml.
/**:
  ros__parameters:
    # s; the physics step (1 kHz), as in the issue; bounds 1e-5 .. 0.01 s.
    dt: 0.001
    # stepper of the arm dynamics: rkam (the chapter's parallel arithmetic mean, default),
    # rkgm1, rkgm2 (its geometric means), rk4 or euler (baselines).
    integrator: rkam
    # Hz of simulated time; 100 Hz default, at most 1000 Hz and at most 1/dt.
    publish_rate: 100.0
    # publish /clock (rosgraph_msgs/Clock) with the simulated time and stamp with it.
    publish_clock: false
    # publish each link's transform on /tf with each joint state, and the fixed ones on the
    # latched /tf_static, for machines without robot_state_publisher (which does this on a
    # ROS install, from /robot_description and /joint_states: so false by default). Live: the
    # two topics exist only while true.
    publish_tf: false
    # simulated seconds per wall second; 1.0 is real time, 0 as fast as possible.
    real_time_factor: 1.0
    # rad, rad, m, rad; assumed home pose: arm stretched along x, quill at the top.
    # Joint 2 slightly bent (0.5 rad) keeps the home pose away from the q2 = 0 singularity.
    initial_positions: [0.0, 0.5, 0.0, 0.0]
    # J; energy gained beyond the actuators' work in one published interval that counts as a
    # numerical blow-up. Assumed: far above RKAM's error at dt = 1 ms (micro-joules), far
    # below any real divergence.
    energy_tolerance: 1.0
