# A planned centre-of-mass path, latched on /lander/guidance/path and returned by PlanPath
# (every path served, re-plans included; ThrustCommand.path_id names the one followed).
# World frame, Z up. Arrays are flat: N nodes, and (N x 3) arrays stored row by row
# (x0, y0, z0, x1, y1, z1, ...). The dynamics are r_ddot = u + gravity.

uint8 STATUS_OPTIMAL = 0            # pinpoint landing, minimum propellant
uint8 STATUS_MIN_LANDING_ERROR = 1  # pinpoint landing impossible: closest reachable point
uint8 STATUS_INFEASIBLE = 2         # no landing possible at all
uint8 STATUS_INVALID_REQUEST = 3    # the request was malformed (see message)
uint8 STATUS_ERROR = 4              # solver failure or internal error

std_msgs/Header header
uint8 status
string message
float64 t_f_s                       # time of flight, s
float64 fuel_kg                     # planned propellant, kg
geometry_msgs/Vector3 gravity       # gravity used by the plan, m/s^2
float64[] t_s                       # (N) node times, s; t_s[0] = 0
float64[] position_m                # (N x 3) centre of mass, m
float64[] velocity_m_s              # (N x 3) m/s
float64[] accel_thrust_m_s2         # (N x 3) thrust acceleration u = F / m, m/s^2
float64[] mass_kg                   # (N) planned mass, kg
float64[] sigma_m_s2                # (N) convexification slack (>= |u|), m/s^2
uint32 path_id                      # number of this path at the guidance node (1, 2, ...; 0: none)
uint32 episode                      # the requesting client's episode (0: not given)
float64 start_time_s                # episode time of t_s[0], s (a re-plan starts in flight)
bool replan                         # a re-plan from a state in flight (false: a release plan)
float64 cpu_time_s                  # CPU time of the guidance process on this plan, s
