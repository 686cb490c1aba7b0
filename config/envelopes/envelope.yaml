# The release envelope the paper claims (paper section 6: "diverts up to 120 m horizontally and
# 100 m vertically"): the distribution `campaign.py --preset envelope` draws its scenarios from.
# Every draw is reproducible from (seed, index) alone; each feature below has its own random
# stream, so switching one off does not move the others.
name: envelope
description: >-
  Release points within the paper's claimed envelope (up to 120 m horizontal divert, 30-100 m
  up), released at rest or moving, in the three winds of Table 1 or a drawn one; the simulated
  vehicle is the one guidance and control believe (no model error, no injected command age).
base:                     # what every draw shares (the keys of a scenario file)
  target: {position_m: [-40.0, -10.0, -1.18], velocity_m_s: [0.0, 0.0, 0.0]}
  constraints: {max_propellant_fraction: 0.7}
  discretisation: {nodes_per_second: 15}
  episode:
    timeout_s: 60.0
    settle_window_s: 5.0
    settle_speed_m_s: 0.01
    max_tilt_deg: 15.0
    bounds_m: {min: [-400.0, -400.0, -20.0], max: [400.0, 400.0, 400.0]}
release:
  horizontal_divert_m: [0.0, 120.0]  # distance from the target, uniform over the disc's area
  altitude_m: [30.0, 100.0]          # world z of the release point (target z -1.18), uniform
velocity:
  fraction: 0.5                      # of the draws released moving; the others at rest
  horizontal_speed_m_s: [0.0, 5.0]   # uniform, in a uniform direction
  vertical_speed_m_s: [-5.0, 0.0]    # uniform; negative is descending
wind:
  shipped: [wind1, wind2, wind3]     # equally likely
  drawn_fraction: 0.25               # of the draws fly a drawn wind instead of a shipped one
  drawn:
    speed_m_s: [0.0, 5.0]            # reference speed, uniform, in a uniform horizontal direction
    log_fraction: 0.5                # of the drawn winds: Table 1 #3's log profile and density;
                                     # the others constant (Table 1 #2's form)
plant:
  fraction: 0.0                      # of the draws whose simulated vehicle differs from the profile
  dry_mass_scale: [0.95, 1.05]       # uniform
  thrust_scale: [0.97, 1.03]         # uniform
latency:
  fraction: 0.0                      # of the draws flown with an injected command age
  models: []                         # --latency models, equally likely
