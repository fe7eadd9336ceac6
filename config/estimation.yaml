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
