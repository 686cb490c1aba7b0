# Parameters of the control node, the one home of their defaults (lander_control.config.
# ControllerConfig reads them; a field left out is the value here). The scenario, profile and
# mode shared with the simulator are in common.yaml.
/**:
  ros__parameters:
    # PD gains of paper section 4.2 (f.9): K_p in 1/s^2, K_d in 1/s, one SISO loop per axis
    kp_position: 3.0
    kd_position: 5.0
    kp_attitude: 3.0
    kd_attitude: 5.0
    # reference point on the guidance path: "kdtree" (paper: nearest planned position, monotone)
    # or "time" (the path at the episode time); kdtree only: project between nodes (true) or
    # snap to the nearest node (false)
    reference_mode: kdtree
    reference_interpolate: true
    # attitude the attitude PD tracks: "upright" (the paper's implementation) or "thrust" (body +Z,
    # the lower thrusters' axis, along the commanded force: lander_control.attitude_reference)
    attitude_reference: upright
    attitude_max_tilt_deg: 15.0       # thrust: largest tilt of the reference from vertical
    attitude_max_rate_deg_s: 20.0     # thrust: largest angular rate of the reference
    attitude_max_accel_deg_s2: 40.0   # thrust: largest angular acceleration of the reference
    attitude_bandwidth_rad_s: 4.0     # thrust: natural frequency of the (critically damped) reference model
    # Problem 3: "slsqp" (the paper's: residual only), "slsqp_fuel" (adds a fuel weight) or
    # "miqp" (propellant plus the eq. 31 residual over the plant's on/off set, solved exactly as
    # a mixed-integer QP by DAQP; the plant's clip then changes nothing)
    allocation_method: slsqp
    fuel_weight: 0.001        # slsqp_fuel: weight of sum(T) / rho_2
    balance_weight: 0.000001  # slsqp_fuel: weight of |T|^2 / rho_2^2, balances the lower set
    miqp_fuel_weight: 0.000001     # miqp: weight c of sum(T) / rho_2 against |Q|^2 / (2 rho_2^2);
                                   # with profile paper (min_on = rho_1) use 0.01
    miqp_regularisation: 1.0e-7    # miqp: tie-break weight (definite Hessian, even lower set)
    max_iterations: 100       # SLSQP iterations per tick
    tolerance: 1.0e-12        # SLSQP ftol on the scaled objective
    # when SLSQP fails (mostly: the wrench is out of reach, so (3) and (4) cannot hold):
    # "bounded_lsq" (the closest reachable wrench, Problem 3 with the equalities relaxed; the
    # previous command if that fails too) or "previous" (repeat the last command)
    on_failure: bounded_lsq
    fallback_torque_weight: 1.0  # bounded_lsq: weight of the torque residual (1: eq. 31's norm)
    # on the ground: "all_feet" cuts every thruster for the rest of the episode once all four
    # feet touch; "none" keeps flying the path's final point
    engine_cutoff: all_feet
    rate_hz: 60.0             # control loop rate; 60 and 120 are the specified rates
    stale_state_timeout_s: 0.1  # no state newer than this: all thrusters off
    # delay compensation (lander_control.delay; not in the paper): predict the state forward by
    # the median command age of the last delay_window_ticks commands flown before computing
    delay_compensation: false
    delay_window_ticks: 30
    # in-flight re-planning (lander_control.replanning; not in the paper): ask the guidance for a
    # new path from the current state at replan_hz (0: no re-planning at all) and, with it on,
    # when the position error passes replan_error_m (0: never), at most once per
    # replan_min_interval_s; an answer later than replan_deadline_s (episode time since the state
    # it started from) or a failed one keeps the path in force and is counted; a new path takes
    # over blended in over replan_blend_s; no re-plan once less than replan_gate_margin_s is
    # left before the gate of the terminal descent (the landing, without one)
    replan_hz: 0.0
    replan_error_m: 0.0
    replan_min_interval_s: 0.25
    replan_deadline_s: 0.25
    replan_blend_s: 0.3
    replan_gate_margin_s: 1.0
