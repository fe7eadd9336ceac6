# The robot's own controller (irf_gait_ros/control/): what turns each cycle's plan into joint
# commands. Loaded by irf_gait_ros.config (validated) for the CLI and as ROS parameters control.*.
# Units: SI. Measured figures behind these values are in the README ("On the simulated robot").
control:
  # Pelvis attitude: the stance leg(s) add the joint torques of a moment -K log(R_ref^T R) - D omega
  # on the pelvis (from the IMU), so the body stays level and the swing foot lands where the plan
  # puts it. Without it the swing leg's reaction tilts the pelvis ~0.07 rad.
  attitude_stiffness_nm_per_rad: 1000.0
  attitude_damping_nms_per_rad: 20.0
  # The same legs push the pelvis horizontally against the COM velocity's deviation from the plan,
  # F = -D (cdot_measured - cdot_planned): 500 N s/m is 10 /s on the 50 kg robot. It damps the
  # sideways rocking of double support that the low joint damping leaves.
  com_damping_ns_per_m: 500.0
  # How much of the measured COM state (placed on the planned footholds) each cycle's MPC starts
  # from: model + gain (measured - model); the planner's own LIP state, which the joints track, is
  # not overwritten. 0: the MPC runs open loop from its own state, as the anchors' MPCs do; on this
  # robot feedback made the walk worse (README).
  com_feedback_gain: 0.0
  # The control cycle's IK. analytic: each 6-DOF leg in closed form (control/leg_ik.py) and the
  # pelvis position iterated to the COM target, exact to 1e-9 m, 0.05 ms a cycle (README, "Real
  # time"). gauss_newton: the whole-body Gauss-Newton of control/kinematics.py, warm-started, with
  # the iterations below (its residuals stay below 1 mm, but it costs 0.2-0.3 ms a cycle). The
  # standing pose is always solved by Gauss-Newton to convergence.
  ik_solver: analytic
  # Each command carries a preview of the plan's next commands (control/preview.py), at the MPC's
  # horizon samples (40 ms apart) up to the first this far ahead: the hardware plays it while no
  # newer command comes (a late or frozen controller), and holds its last point past its end. 0.12 s:
  # three points ahead, beyond the 100 ms freeze the robot must survive (README, "Real time").
  preview_horizon_s: 0.12
  # A new preview every 20 ms (every fifth command), not with each: it costs 1 ms of the planner's
  # cycle and as much again in the bridge's parsing, which on this 2-core machine the real-time loop
  # cannot spare. The hardware plays the newest from its own start: 0.12 s reaches at least 0.10 s
  # past the newest command. Made only while something listens on joint_trajectory.
  preview_period_s: 0.02
  # Gauss-Newton iterations per 4 ms cycle, warm-started from the last cycle's solution: the targets
  # move a few millimetres per cycle, so two leave residuals far below 1 mm and 0.01 rad (measured).
  ik_iterations_per_cycle: 2
  # The pelvis tilted this far from level (the IMU's attitude) is a fallen robot: the planner stops
  # walking (FAULT) and holds the standing command until the pelvis is level again, rather than walk
  # its plan on the ground. 0.8 rad: no walk here recovered from a tilt near it (the simulator counts
  # a fall at the same tilt, sim.fall_tilt_rad), and a walk's own pelvis tilt stays under 0.1 rad.
  fall_tilt_rad: 0.8
  # The stabilizer (control/stabilizer.py): the MPC's plan runs open loop from its own state, as the
  # anchors' MPCs do, and the commanded ZMP is the planned one plus k_p times the DCM error
  # (Murooka's BaselineWalkingController; Englsberger 2015), realized as the pelvis force
  # -m omega^2 (p_cmd - p_plan) beside the COM damping above. k_p must exceed 1 for the DCM error
  # to decay (rate omega (k_p - 1)); 2 is the anchors' choice, and 1.5 and 3 measured no better.
  stabilizer: true
  dcm_gain: 2.0
  dcm_integral_gain: 0.0
  dcm_integral_leak_s: 1.0
  # The commanded centre of pressure of each foot is clipped this far inside its sole.
  stabilizer_sole_margin_m: 0.01
  # Step adjustment (control/step_adjuster.py; Khadiv et al. 2016's DCM offset): in single support
  # the swing foot's foothold moves, in the IRF, by the DCM error (against the plan's) predicted at
  # touch-down (Eq 5, the ZMP held where the stabilizer holds it) beyond the deadband; once the foot
  # is down the plan's own COM state follows the robot by the share of the error so stepped. The MPC
  # plans on the moved foothold (planning/step_shift.py); later footholds are the commanded walk's.
  # Off by default: measured (docs/results.md, "Pushes"), it buys margin sideways (the 0.67 m
  # turn's outward and inward) and costs it forward (29 against >= 50 N s). The deadband is what the
  # ankles take, about the sole's lateral half-width less the MPC's margin (0.07 - 0.015 m).
  # Reach: the legs are 0.76 m hip to ankle, the ankles 0.66 m below the hips, so a foot reaches
  # 0.37 m from below its hip with the knee straight; 0.25 m outward and 0.2 m ahead of a 0.33 m
  # step leave the knee bent. Back, a step can shrink to nothing (0.3 m). Inward the swing foot
  # passes the stance foot 1 cm from it (standing: 0.15 m apart, 0.14 m wide soles): derived from
  # the plan, not configured. In the swing's last 40 ms (one MPC sample) the foot lands where it is
  # going; it is redirected at most 4 m/s (a 20 cm move in the last 0.1 s of a swing), each change a
  # cubic from where the foot is. The DCM error is observed (Eq 5 from the measured ZMP, corrected
  # toward the estimate's over 25 ms: about six cycles, so a one-cycle jump of the estimate moves it
  # by a seventh and a push, which the model does not know, is followed within 0.05 s; no other
  # time constant was measured).
  step_adjustment: false
  step_adjust_deadband_m: 0.05
  step_adjust_max_outward_m: 0.25
  step_adjust_max_forward_m: 0.2
  step_adjust_max_backward_m: 0.3
  step_adjust_freeze_s: 0.04
  step_adjust_max_rate_mps: 4.0
  step_adjust_dcm_time_constant_s: 0.025
  # Foot damping (Kajita 2010; lipm_walking_controller's foot damping control), in single support:
  # the stance ankle's target angle moves at A times the torque error of its CoP (commanded minus
  # measured by the F/T sensor, times the normal force), and leaks back with foot_damping_leak_s.
  # Off (0) by default, measured at 2 km/h, r 0.67 m: A = 0.025 rad/(N m s) (a 50 ms loop on the
  # 800 N m/rad ankle servo) halves the mid-swing measured-minus-commanded error (0.4-0.6 cm), but
  # the touch-downs, which dominate it, do not follow, and the forward error grows from 1.88 to
  # 2.06 cm RMS. Without the leak its offsets wind up and the forward error reaches 2.8 cm.
  foot_damping_rad_per_nms: 0.0
  foot_damping_leak_s: 0.05
  # Contact-aware feet (control/foot_force.py; after Kajita et al. 2010, Sec. III.E): each cycle each
  # sole's height target moves at A times its measured normal force's error against the share of the
  # feet's total the commanded ZMP gives it, times the share it is not to carry, and leaks back to
  # the plan's height in T. A landing foot short of a lower floor is lowered until it carries its
  # share; a foot loaded early, and the trailing foot before lift-off, are lifted off their load.
  # 3e-4 m/(N s), 0.1 s: on the 1 cm step down, step up and 2-degree slope the ZMP errors fall by a
  # fifth to a third and the step down's DCM error from 15 to 3 cm; on the flat floor they cost
  # 0.1 cm forward. 5e-4 and 1e-3 made the touch-downs chatter; a 1 s leak held less of the floor
  # (docs/results.md, "Contact-aware feet"). 3 cm: three times the steps of config/terrain/.
  foot_force_admittance_m_per_ns: 0.0003
  foot_force_leak_s: 0.1
  foot_force_max_offset_m: 0.03
  # Touch-downs on contact (control/touchdown.py; with step adjustment, its timing part): a swing sole
  # loaded with touchdown_force_n between touchdown_window_s and touchdown_min_lead_s before its
  # landing ends the swing where it is: its foothold moves there and the walk's timeline moves on to
  # the double support (later steps come that much sooner). The unpushed walk's soles meet the floor
  # 24-28 ms early (the stance leg sags, the soft contact): ended there too, every step was 25 ms
  # short and pushes fell that step adjustment alone took (docs/results.md, "Pushes"). 100 N: well
  # above the unpushed impact's first cycle (30-60 N); 0.15 s: a quarter of the swing at 0.6 s steps.
  touchdown_force_n: 100.0
  touchdown_window_s: 0.15
  touchdown_min_lead_s: 0.045
