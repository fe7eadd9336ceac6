# Receding-horizon MPC of Eqs 9 and 14-17 (intrinsically stable MPC with an anticipative tail).
mpc:
  control_period_s: 0.004      # Sec. 5: T_sample, one MPC cycle
  # The horizon is sampled coarser than the control cycle: a 1.2 s horizon at 4 ms would be 300
  # variables per axis (tens of ms per dense solve here). Its first interval is one control period,
  # so the input that is applied is the one that was optimised; the rest are 40 ms apart.
  horizon_sample_s: 0.04
  horizon_s: 1.2               # at least one 1 km/h step; the stability constraint adds the tail
  tail_duration_s: 4.0         # how far the anticipative tail integral runs past the horizon (>> 1/omega)
  weight_com_velocity: 1.0     # Eq 16: COM velocity's deviation from its average
  weight_zmp_velocity: 1.0e-4  # small, keeps the QP strictly convex (method notes, Eq 16)
  weight_zmp_reference: 1.0    # pulls the ZMP toward the middle of the AZR (IS-MPC), away from its edges
  zmp_margin_m: 0.015          # the AZR used by the MPC lies this far inside the support polygon
  # At the toe and the heel the margin is larger: on the simulated robot the measured ZMP runs
  # several cm ahead of or behind the LIP's in single support (the swing leg's momentum), and a
  # ZMP planned near the toe tips the stance foot (measured: 2 km/h straight falls at 1.5 cm and
  # walks 12 steps at 4.5 cm). The lateral offsets of Sec. 5 stay in their band (case b: 1.02 cm).
  zmp_margin_forward_m: 0.045
  # Not in the paper: how far (IRF x) the COM may sit from the ZMP towards the turn centre, which
  # the legs can follow with the feet at +-w_hip/2; a turn whose v^2 h / (g r) needs more is refused.
  com_lateral_limit_m: 0.20
  # Not in the paper: the LIP's ZMP misses the legs' angular momentum about the COM (the swing leg
  # sweeping forward below it), some 5 cm at 2 km/h on this robot. With this on, every model plans
  # with that momentum as a known ZMP shift (planning/momentum.py), so the ZMP it plans is the one
  # the feet must make. Off: the paper's plain LIP (irf-gait paper always plans so).
  leg_momentum: true
  hip_height_m: 0.74           # the hip joints' height in the standing IK posture (a test checks it)
  solver_eps_abs: 1.0e-7
  solver_max_iter: 200
