# Gait defaults: the paper's fast case (2 km/h, r_c = 0.67 m, turning right). Every CLI flag and
# every TurnCommand overrides these per walk; the shares and heights are the choices the paper leaves open.
gait:
  step_length_m: 0.33          # Sec. 5: D_step (COM arc length per step)
  step_duration_s: 0.6         # 2 km/h at D_step 0.33 m (1.2 s gives the paper's 1 km/h case)
  radius_m: 0.67               # Sec. 5: COM turning radius r_c; .inf = straight
  direction: right             # right or left
  steps: 12                    # swing phases; the last one brings the feet side by side
  model: irf                   # irf (the paper), lip (the paper's "previous LIP"), world (2-D LIP in world)
  # Not in the paper: share of each step spent in double support. 0.2 leaves 0.12 s at 0.6 s steps,
  # three MPC horizon samples, for the ZMP to cross from foot to foot.
  double_support_ratio: 0.2
  swing_height_m: 0.05         # not in the paper: apex of the swing foot above the ground
  start_duration_s: 1.0        # standstill in double support before the first step
  # A velocity command's walk from rest (cmd_vel, --twist; not from feet a walk left apart or
  # halted, which keep start_duration_s) lifts its first foot sooner: a robot
  # driven by nav2 or a joystick is to follow the command within a step. 0.6 s, one step of
  # 0.6 s: the square of docs/twists/ lagged 2.47 steps on its first side after 1.0 s, and the
  # ZMP still crosses to the first stance foot in the MPC's horizon (docs/results.md).
  twist_start_duration_s: 0.6
  end_duration_s: 1.2          # double support after the last step, to come to rest
  # Velocity commands (cmd_vel, --twist; planning/twist.py), body frame. A command beyond these is
  # saturated (a mix of axes onto the ellipsoid through them) and the status says so. Measured
  # (docs/results.md, "Omnidirectional walking"): forward is the paper's fast case (0.33 m in
  # 0.6 s); backward walked to 0.7 m/s and sideways to 0.4 m/s alone, but their corners with a turn
  # did not, so these keep room for the mix (and a sideways walk's forward ZMP error under 2.5 cm).
  # The yaw rate is the hip yaw's in place: the turning foot opens 2 wz T <= 0.7 rad per step.
  max_forward_mps: 0.55
  max_backward_mps: 0.25
  max_lateral_mps: 0.15
  max_yaw_rate_radps: 0.55
  cmd_vel_timeout_s: 0.5       # nav2's controllers publish at 20 Hz: ten commands lost
