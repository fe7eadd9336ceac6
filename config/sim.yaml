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
  # Actuation: torque limits (N m) of the joint servos below.
  hip_torque_limit_nm: 200.0
  knee_torque_limit_nm: 250.0
  ankle_torque_limit_nm: 150.0
  upper_body_torque_limit_nm: 60.0
  # Joint impedance control, run by the simulated hardware at every physics step:
  #   tau = tau_ff + K (q_cmd - q) + D (qdot_cmd - qdot), clipped to the torque limits above,
  # with tau_ff the inverse-dynamics torque the controller sends with each command (effort). A stiff
  # position servo makes the two legs a rigid closed chain in double support: a millimetre of
  # touch-down error then becomes a kilonewton and the robot hops (measured with PyBullet's
  # position control). 800 N m/rad gives the bent leg about 2e4 N/m vertically, so that millimetre
  # is some 20 N; the feedforward carries the weight, so the joints still track to about 0.01 rad.
  leg_stiffness_nm_per_rad: 800.0
  # Explicit damping is stable while D dt / I < 2 for the lightest link it moves: a foot in the air,
  # I ~ 0.007 kg m^2 about the ankle, so D < 14 at dt = 1 ms (4 substeps). 6 keeps a margin; 20 at
  # 8 substeps walks as well (measured) at half the realtime factor.
  leg_damping_nms_per_rad: 6.0
  upper_body_stiffness_nm_per_rad: 200.0
  upper_body_damping_nms_per_rad: 2.0
  # Pelvis attitude control (sim_bridge/commander.py): the stance leg(s) add the joint torques of a
  # moment -K log(R_ref^T R) - D omega on the pelvis, so the body stays level and the swing foot
  # lands where the plan puts it. Without it the swing leg's reaction tilts the pelvis ~0.07 rad.
  attitude_stiffness_nm_per_rad: 1000.0
  attitude_damping_nms_per_rad: 20.0
  # The same legs push the pelvis horizontally against the COM velocity's deviation from the plan:
  # F = -D (cdot_measured - cdot_planned). 500 N s/m is 10 /s on the 50 kg robot. It damps the
  # sideways rocking of double support that the low joint damping leaves. Measured at 2 km/h,
  # r 0.67 m: 0 / 300 / 500 / 600 / 1000 N s/m give 2.83 / 2.18 / 2.22 / 2.26 / 2.49 cm lateral
  # ZMP error RMS; 2 km/h straight, 3.91 cm at 0 and 0.63 cm at 500.
  com_damping_ns_per_m: 500.0
  # How much of the measured COM state (placed on the planned footholds) each cycle's MPC starts
  # from: model + gain (measured - model); the planner's own LIP state, which the joints track, is
  # not overwritten. Measured at 2 km/h, r 0.67 m: 0 walks with 2.22 cm lateral ZMP error RMS, 0.1
  # with 2.33 cm, 0.3 with 2.53 cm, and at 1 the MPC finds no solution in the sixth step: this
  # robot tracks its COM with its joints, so the MPC's corrective ZMP is executed only through the
  # COM it plans, a cycle late, and the feedback adds the servo lag to the plan. Pushed sideways for
  # 0.1 s mid-walk, the robot walks on after 150 N at 0 and falls after 100 N at 0.3. So the
  # default is 0 (README); the COM damping above is the feedback that helps.
  com_feedback_gain: 0.0
  # Physics.
  # irf-gait sim steps the physics in a process of its own while the controller prepares the next
  # cycle (sim_bridge/physics_process.py): the same walk (to rounding) on two cores.
  parallel_physics: true
  physics_substeps: 4            # per 4 ms control period: 1 ms physics steps
  solver_iterations: 60
  friction: 1.0                  # sole-ground Coulomb friction
  spinning_friction: 0.03        # m; resists yaw slip of a foot on the ground
  contact_stiffness: 3.0e5       # N/m, soft contact so the sole pressure spreads over the contact points
  contact_damping: 3.0e3         # N s/m
  settle_s: 1.0                  # standing still before the walk starts
  fall_height_m: 0.55            # the base below this height = fallen
  fall_tilt_rad: 0.8             # or the pelvis tilted this far from level (a tumbling robot bounces back up)
  # Walks are compared (irf vs lip) only while both are upright: within this tilt of level. A robot
  # that is tipping over has its ZMP at a sole edge whatever was planned (measured: a walking robot
  # stays within 0.05 rad; one that falls passes 0.2 rad some 0.3 s before its pelvis drops).
  upright_tilt_rad: 0.2
