# The improved GNC: the paper's parts, chosen and tuned for a plan the vehicle can fly and a soft
# vertical touchdown (README, "The improved GNC"). Copy this file to make a variant and select it
# by path: run_all.py --gnc my_gnc.yaml.
name: improved
description: >-
  Plan within the attitude limit and the lower thrusters' balanced thrust band, ending in a
  vertical descent; time-indexed reference; body +Z along the commanded force; fuel-aware
  mixed-integer allocation.
control:                              # parameters of config/nodes/control.yaml
  kp_position: 4.0                    # position PD: natural frequency 2 rad/s, critically damped;
  kd_position: 4.0                    # lateral force goes through the attitude, so keep it slower
                                      # than the paper's 3 / 5 loop's fast pole (4.3 rad/s)
  reference_mode: time                # the plan at the episode time: the plan is a schedule
  attitude_reference: thrust          # the lower thrusters' axis along the commanded force
  attitude_max_tilt_deg: 15.0         # also the plan's thrust-pointing cone (attitude_limit below)
  attitude_max_rate_deg_s: 30.0
  attitude_max_accel_deg_s2: 90.0
  attitude_bandwidth_rad_s: 2.0       # the command is followed through the plan's tilt rate; the
                                      # slow model keeps the position loop's margin to delay
  allocation_method: miqp             # propellant + eq. 31 residual over the plant's on/off set
  miqp_fuel_weight: 0.001             # trims below ~0.25 kN of lateral force by attitude, not by
                                      # four upper thrusters lit at their minimum
  replan_hz: 2.0                      # re-plan from the current state twice a second ...
  replan_error_m: 0.5                 # ... and whenever the position error passes 0.5 m
                                      # (README, "Re-planning"; --replan-hz 0 turns it off);
                                      # how the guidance re-plans (search, solvers): the
                                      # defaults of lander_guidance.replan.ReplanOptions
guidance:                             # plan options, set on every scenario flown
  constraints:
    max_thrust_tilt_deg: attitude_limit   # thrust pointing within the controller's tilt limit
    max_lateral_jerk_m_s3: 3.0        # lateral thrust turns at most ~17 deg/s at |u| = 10 m/s^2,
                                      # within the attitude rate; vertical at release and gate
    thrust_margin: 0.1                # keep 10 % of the lower thrusters' balanced band free
  time_of_flight: searched            # its own fuel-optimal t_f (with these limits), unless the run
                                      # asks for one (--tof searched|paper)
  terminal_descent:                   # the last metres straight down at a constant low speed
    gate_height_m: 2.0
    speed_m_s: 0.28                   # touchdown at most 0.3 m/s; 0.4 burned 56-57 kg less
profiles:                             # per vehicle profile
  paper:                              # min_on = rho_1: a trim by the upper thrusters costs kN
    control:
      miqp_fuel_weight: 0.01
      attitude_bandwidth_rad_s: 6.0   # so the attitude, not the coarse upper thrusters, corrects
