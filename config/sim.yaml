# The simulated BHR-6 body (built to Table 1 in robot.yaml) and the PyBullet physics.
# All link figures live here; irf_gait_ros/robot/description.py lays them out as the URDF.
# The controller's gains are in control.yaml.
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
  # Physics.
  # irf-gait sim steps the physics in a process of its own while the controller prepares the next
  # cycle (sim_bridge/physics_process.py): the same walk (to rounding) on two cores. With
  # control.com_feedback_gain > 0 the MPC needs each new state before it plans, and the loop is serial.
  # PyBullet is the package's engine; MuJoCo (its own soft-contact model, sim_bridge/mujoco_sim.py)
  # walks the same robot beside it, so that no closed-loop figure is an artefact of one contact model.
  engine: pybullet
  parallel_physics: true
  physics_substeps: 4            # per 4 ms control period: 1 ms physics steps
  solver_iterations: 60
  friction: 1.0                  # sole-ground Coulomb friction
  # No torsional (spinning) friction on top of the sole's contact points, on either engine. A flat
  # sole resists spinning by the sliding friction spread over its area, which both engines already
  # give at its contact points (four corners: up to mu * 245 N * 0.14 m ~ 34 N m a foot): a
  # torsional term counts it twice. And on PyBullet it corrupts the F/T sensors: Bullet's joint
  # force feedback leaves the torsional rows out (btMultiBodyConstraintSolver::
  # solveGroupCacheFriendlyFinish writes back the normal and the two sliding rows only), so at rest
  # each ankle read a yaw moment of 1.6 N m and a side force of 1.7 N that no floor exerts
  # (docs/results.md). At 0.03 m the walks of the README's table were the same within 0.06 cm.
  spinning_friction: 0.0         # m
  contact_stiffness: 3.0e5       # N/m, soft contact so the sole pressure spreads over the contact points
  contact_damping: 3.0e3         # N s/m
  settle_s: 1.0                  # standing still before the walk starts
  fall_height_m: 0.55            # the base below this height = fallen
  fall_tilt_rad: 0.8             # or the pelvis tilted this far from level (a tumbling robot bounces back up)
  # Walks are compared (irf vs lip) only while both are upright: within this tilt of level. A robot
  # that is tipping over has its ZMP at a sole edge whatever was planned (measured: a walking robot
  # stays within 0.05 rad; one that falls passes 0.2 rad some 0.3 s before its pelvis drops).
  upright_tilt_rad: 0.2
  # Sensor noise, white and Gaussian per 4 ms sample (1 sigma), on what the simulated hardware gives
  # the robot stack (the ground truth for evaluation stays exact). Levels of the parts a robot of
  # this size carries:
  sensor_noise: true
  noise_seed: 7
  # 17-bit absolute joint encoders (2 pi / 2^17 = 4.8e-5 rad per count), and their velocity by
  # differences filtered to the 4 ms cycle.
  encoder_noise_rad: 5.0e-5
  joint_velocity_noise_radps: 0.01
  joint_effort_noise_nm: 0.5     # joint torque from motor current, ~1 % of the leg torques
  # An industrial MEMS IMU (Xsens MTi-300 class): gyro 0.01 deg/s/sqrt(Hz) and accelerometer
  # 60 ug/sqrt(Hz) over the 125 Hz of a 4 ms sample; its attitude filter's sample-to-sample noise.
  gyro_noise_radps: 0.0020
  accelerometer_noise_mps2: 0.0066
  imu_orientation_noise_rad: 0.001
  # Six-axis ankle F/T sensors (ATI Mini85 class: resolution 1/8 N and 1/80 N m; noise a few counts).
  ft_force_noise_n: 0.5
  ft_moment_noise_nm: 0.03
