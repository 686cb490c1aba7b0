# The vehicle against the guidance path in force, one message per state in flight, published by
# the bridge (lander_viz.bridge_node) on /lander/tracking_error for plots. The reference is the
# path at the state's t_s (time-indexed, like the report's headline RMSE). header.stamp: the
# state's; frame_id "world".

std_msgs/Header header
uint32 episode
uint64 tick                             # simulator tick of the state
float64 t_s                             # simulation time since release, s
geometry_msgs/Vector3 position_error_m  # r - r_ref, world frame, m
float64 position_error_norm_m           # |r - r_ref|, m
geometry_msgs/Vector3 velocity_error_m_s  # v - v_ref, world frame, m/s
float64 velocity_error_norm_m_s         # |v - v_ref|, m/s
float64 attitude_error_deg              # rotation angle from the upright reference, deg
float64 mass_error_kg                   # m - m_ref, kg
float64 thrust_total_n                  # sum of the eight thrusts last applied, N
float64 residual_q_n                    # allocation residual |Q| of the latest command, N
