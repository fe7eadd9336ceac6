# The robot's state estimator (irf_gait_ros/estimation/): IMU attitude + leg kinematics anchored at
# the stance feet. Loaded by irf_gait_ros.config (validated) for the CLI and as ROS parameters.
estimation:
  # Contact from the ankle F/T normal force, with hysteresis: in above 60 N (12 % of the weight),
  # out below 30 N, so a grazing touch-down or a slow lift-off does not chatter.
  contact_on_n: 60.0
  contact_off_n: 30.0
  # The kinematic COM velocity carries the encoders' velocity noise (0.01 rad/s on 0.8 m legs:
  # ~1 cm/s), which the DCM feedback would pass on to the ZMP. A first-order low-pass of 10 ms
  # halves it (white noise: sqrt(dt / 2 tau)) at a lag the DCM loop (rate omega (k_p - 1) = 3.5 /s)
  # does not feel.
  com_velocity_time_constant_s: 0.01
  # What the sensors can give (reading_guard.py): a reading past it is a glitch, dropped and counted.
  # The ankle F/T sensors: 2500 N and 250 N m per axis, 3.5 times the largest the simulated robot
  # reads (700 N and 77 N m, a 2 km/h turn pushed by 30 N s); a 50 kg robot's landing stays far below.
  ft_force_range_n: 2500.0
  ft_moment_range_nm: 250.0
  # The pelvis IMU: the full scales of common MEMS IMUs (2000 deg/s, 24 g: e.g. the BMI088).
  gyro_range_radps: 34.9
  accel_range_mps2: 235.0
  # An encoder cannot read a joint far past its mechanical stop: 0.2 rad past it is a glitch.
  encoder_margin_rad: 0.2
  # The robot's time (the last estimate's stamp) moves by 4 ms a cycle, by up to 5 cycles when the
  # robot loop catches up: a reading stamped more than 0.5 s later (the planner's com_timeout_s) is
  # from another clock. 10 complete cycles in line off the robot's time with no estimate on it in
  # between (40 ms of a whole robot's readings, which no burst of bad packets is, while the robot
  # runs) are a restarted robot: its time is taken.
  max_reading_gap_s: 0.5
  restart_after_cycles: 10
