# AdeptThree SCARA simulator dynamics, computed-torque gains and the chapter-2 2-link preset
# (SI units, REP 103). Schemas: DYNAMICS_PARAMS and CHAPTER_PARAMS in
# scara_ros/core/physics/dynamics.py, CONTROL_PARAMS in scara_ros/core/physics/computed_torque.py,
# PAYLOAD_PARAMS in scara_ros/core/physics/payload.py.
# Joint order: joint1 (rad), joint2 (rad), joint3 = d3 (m, down positive), joint4 (rad).
# Link lengths l1, l2 of the AdeptThree are the kinematic ones of config/arm.yaml.
# Source for the chapter preset: "Solution to a System of Second Order Robot Arm by Parallel
# Runge-Kutta Arithmetic Mean Algorithm" (S. Senthilkumar, A. R. Mt Piah, in Robot Arms,
# InTech 2011). Floats only (0.0, not 0): ROS 2 types a list with an integer differently.
/**:
  ros__parameters:
    dynamics:
      # kg; assumed: [elbow, end of link 2] lumped masses of the 2-link model (the elbow one
      # holds link 1 and the joint-2 drive, the other link 2 and the joint-3/4 drives); the
      # chapters give no AdeptThree masses; plausible for a 1 m reach SCARA.
      link_mass: [20.0, 10.0]
      # kg; assumed: moving mass of the joint-3 quill with the tool flange; rides on the end of
      # link 2 too (added to its lumped mass by the model).
      quill_mass: 4.0
      # kg; assumed: a light tool load; the chapter gives a payload of about 25 kg at most.
      payload_mass: 2.0
      # kg m^2; assumed: quill, flange and tool about the joint-4 axis (a 6 kg cylinder of
      # about 8 cm radius: 0.5 m r^2 = 0.02).
      wrist_inertia: 0.02
      # N m s/rad, N m s/rad, N s/m, N m s/rad; assumed: geared-drive viscous friction of the
      # order of a few per cent of the effort limits per unit speed.
      viscous_friction: [5.0, 3.0, 20.0, 0.05]
      # N m, N m, N, N m; assumed: about 12 rad/s^2 for joint 1 at full reach, 6 g for the
      # quill against gravity, 1000 rad/s^2 for the wrist; not in the chapters.
      effort_limit: [300.0, 150.0, 400.0, 20.0]
      # m/s^2; standard gravity (CGPM 1901, exact by definition).
      gravity: 9.80665
      # unit vector, base frame; floor-mounted arm: gravity along -z, so no gravity torque on
      # joints 1-2 and the quill pulls along +d3.
      gravity_direction: [0.0, 0.0, -1.0]
    control:
      # rad/s per joint; assumed: closed-loop natural frequency of the computed-torque loop,
      # well below the 1 kHz step rate (omega dt = 0.02..0.03) and settling in about 0.3 s.
      natural_frequency: [20.0, 20.0, 30.0, 30.0]
      # dimensionless per joint; assumed: critical damping, no overshoot without saturation.
      damping_ratio: [1.0, 1.0, 1.0, 1.0]
      # known: the computed-torque model includes a payload attached by scara/set_payload
      # (exact model, the error dynamics above); nominal: it keeps the arm without it, so the
      # payload is a model error the servo terms must absorb (docs/payload.md).
      payload_model: known
    payload:
      # kg; the chapter's AdeptThree carries about 25 kg; beyond the tool's own load above.
      max_mass: 25.0
      # m; assumed: a gripper and its part reach at most 0.3 m from the tool point.
      max_offset: 0.3
      # kg m^2; assumed: a 25 kg plate of 0.6 m by 0.6 m about its centre is 1.5 kg m^2.
      max_inertia: 1.5
    chapter:
      # kg; the chapter: M1 = 2 kg, M2 = 5 kg, point masses at the link ends.
      link_mass: [2.0, 5.0]
      # m; assumed: d1 = d2 = 1 m; the chapter sets d1 = d2 but its value was lost in the
      # extraction; 1 m is the usual value in this literature.
      link_length: [1.0, 1.0]
      # m/s^2; assumed: standard gravity; the chapter's value of g was not printed.
      gravity: 9.80665
      # unit vector, plane frame (x along link 1 at q1 = 0); derived: the chapter's gravity
      # terms go with sin q1 and sin(q1 + q2) of a "double inverted pendulum", i.e. gravity
      # along -x in the plane of motion, q = 0 straight up.
      gravity_direction: [-1.0, 0.0, 0.0]
