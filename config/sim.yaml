# The simulated BHR-6 body (built to Table 1 in robot.yaml) and the PyBullet physics.
# All link figures live here; sim_bridge/robot_model.py generates the URDF from them.
sim:
  # Segment lengths (m). Sole to ankle + shank + thigh = 0.84 m hip height with straight legs; the
  # head top is at 0.84 + waist + torso + neck-to-head-centre + head radius = 1.65 m (Table 1).
  ankle_height_m: 0.08
  shank_length_m: 0.38
  thigh_length_m: 0.38
  waist_height_m: 0.12
  torso_length_m: 0.44
  head_offset_m: 0.14
  head_radius_m: 0.11
  shoulder_width_m: 0.40
  upper_arm_length_m: 0.28
  forearm_length_m: 0.26
  # Link masses (kg), summing with the small joint links to robot.mass_kg (50 kg).
  pelvis_mass_kg: 8.3
  torso_mass_kg: 13.5
  head_mass_kg: 3.5
  upper_arm_mass_kg: 1.5
  forearm_mass_kg: 1.1
  thigh_mass_kg: 4.0
  shank_mass_kg: 2.8
  foot_mass_kg: 1.2
  joint_link_mass_kg: 0.25       # each small link between co-located joint axes (hip, ankle, shoulder, neck)
  # Actuation (position control with torque limits, N m).
  hip_torque_limit_nm: 200.0
  knee_torque_limit_nm: 250.0
  ankle_torque_limit_nm: 150.0
  upper_body_torque_limit_nm: 60.0
  # PyBullet POSITION_CONTROL gains (dimensionless). 0.3 damps the stance vibration modes that
  # 0.6 and above excite (measured: ZMP noise while swaying in double support).
  position_gain: 0.3
  velocity_gain: 1.0
  # Double-support leg compliance (sim_bridge/stabilizer.py, foot force difference control).
  # Below 1 / (contact stiffness x control period) = 1e-4: a larger gain makes the feet chatter.
  force_difference_gain_m_per_ns: 2.0e-5
  force_difference_time_constant_s: 0.5
  force_difference_limit_m: 0.02
  # How much of the measured COM state the MPC starts from each cycle (1 = the measurement alone,
  # 0 = the planner's own model); see the README for what each value does on this robot.
  com_feedback_gain: 0.0
  # Pelvis attitude correction (sim_bridge/commander.py): integrator gain on the measured tilt.
  attitude_gain_per_s: 50.0
  # Physics.
  physics_substeps: 8            # per 4 ms control period: 0.5 ms physics steps
  solver_iterations: 60
  friction: 1.0                  # sole-ground Coulomb friction
  spinning_friction: 0.03        # m; resists yaw slip of a foot on the ground
  contact_stiffness: 3.0e5       # N/m, soft contact so the sole pressure spreads over the contact points
  contact_damping: 3.0e3         # N s/m
  settle_s: 1.0                  # standing still before the walk starts
  fall_height_m: 0.55            # the base below this height = fallen
