# Input set 1 of the paper's Table 2: wind #1, r_0 = (40, 40, 60), r_target = (-40, -10, -1.18).
name: table2-1
description: "Table 2 row 1: wind #1, r_0 (40, 40, 60), released at rest, upright"
wind: wind1
initial: {position_m: [40.0, 40.0, 60.0], velocity_m_s: [0.0, 0.0, 0.0]}
target: {position_m: [-40.0, -10.0, -1.18], velocity_m_s: [0.0, 0.0, 0.0]}
constraints:
  max_propellant_fraction: 0.7   # lambda of eq. 19
  glide_slope_deg: null          # off
  max_speed_m_s: null
  max_descent_speed_m_s: null
  max_vertical_accel_m_s2: null
discretisation: {nodes_per_second: 15}
time_of_flight_s: paper           # the paper's t_f (paper.t_f_guidance_s); --tof searched: the optimum
episode:
  timeout_s: 60.0
  settle_window_s: 5.0
  settle_speed_m_s: 0.01
  max_tilt_deg: 15.0
  bounds_m: {min: [-400.0, -400.0, -20.0], max: [400.0, 400.0, 400.0]}
paper:                            # the published figures of this input set (Table 2)
  t_f_guidance_s: 13.00
  t_f_measured_s: 12.34
  rmse_position_m: 0.29
  rmse_velocity_m_s: 0.70
  rmse_attitude: 0.01
  rmse_mass_kg: 139.36
  rmse_mass_rate_kg_s: 109.80
  pr_sched_attitude: 0.22
  pr_sched_mass_rate: 0.56
  pr_q_attitude: 0.21
  pr_q_mass_rate: 0.37
  pr_q_sched: 0.43
