# The simulated BHR-6 (Table 1 of the paper) and the choices the paper leaves open about it.
# Units: SI (m, kg, s). Loaded by irf_gait_ros.config (validated) for the CLI and as ROS parameters.
robot:
  dof: 23                 # Table 1: degrees of freedom (two 6-DoF legs, waist, arms, head)
  mass_kg: 50.0           # Table 1
  height_m: 1.65          # Table 1
  foot_length_m: 0.24     # Table 1: sole length (x of the foot frame, forward)
  foot_width_m: 0.14      # Table 1: sole width
  hip_width_m: 0.15       # Table 1: lateral distance between the two feet (w_hip of Eqs 19-20)
  # Not in the paper. 0.80 m for a 1.65 m robot (COM ~0.48 of the height, knees bent) reproduces
  # the paper's Sec. 5 offsets within ~20 % through v^2 h / (g r); one value serves every case.
  com_height_m: 0.80
  gravity_mps2: 9.81
