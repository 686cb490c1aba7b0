# Status of the current episode, published by the simulator on /lander/episode_status whenever
# it changes (latched). header.stamp: simulation time.

uint8 OUTCOME_NONE = 0              # still running
uint8 OUTCOME_LANDED = 1
uint8 OUTCOME_BODY_CONTACT = 2
uint8 OUTCOME_TILT = 3
uint8 OUTCOME_OUT_OF_PROPELLANT = 4
uint8 OUTCOME_OUT_OF_BOUNDS = 5
uint8 OUTCOME_TIMEOUT = 6
uint8 OUTCOME_NOT_SETTLED = 7
uint8 OUTCOME_ABORTED = 8           # ended from outside (a reset, or the bringup: a node stopped, interrupted)
uint8 OUTCOME_HARD_LANDING = 9      # first foot contact faster than the scenario's limit
uint8 OUTCOME_NOT_FLOWN = 10        # ended before release: no plan the scenario flies, or a node stopped
uint8 OUTCOME_COMMANDS_LOST = 11    # in flight, no command arrived for the simulator's command_loss_s

uint8 GUIDANCE_UNKNOWN = 255        # guidance_status before the release command arrived

std_msgs/Header header
uint32 episode
uint8 phase                         # LanderState.PHASE_*
uint8 outcome                       # OUTCOME_* above
string reason                       # human-readable reason of the outcome
float64 t_s                         # simulation time since release, s
uint64 tick                         # simulator tick
float64 touchdown_speed_m_s         # centre of mass speed at first foot contact, m/s (NaN before)
float64 miss_distance_m             # distance of the centre of mass from r_target, m (NaN before)
float64 miss_horizontal_m           # horizontal part of it, m (NaN before)
float64 fuel_used_kg                # propellant burned since release, kg
uint64 stale_commands               # ticks run "all off" because the command was too old
uint64 rejected_commands            # commands refused (NaN, infinite or negative thrusts)
uint64 oversize_commands            # commands above the profile's thrust limit per thruster (clipped)
uint64 clock_deadline_misses        # fast mode: /clock advances made because the wall-clock deadline passed before the controller had done its work for the instant (0 in the other modes)
float64 touchdown_vertical_speed_m_s    # downward part of touchdown_speed_m_s, -v_z, m/s (NaN before)
float64 touchdown_horizontal_speed_m_s  # horizontal part of it, |v_xy|, m/s (NaN before)
float64 touchdown_tilt_deg          # tilt of body +Z from vertical at the first foot contact, deg
float64 max_tilt_in_flight_deg      # largest tilt from release to the first foot contact, deg
uint8 guidance_status               # GuidancePath.STATUS_* the release command carried (GUIDANCE_UNKNOWN before)
string guidance_message             # the guidance's reason when its status is not optimal ("" otherwise)
string faults                       # the faults injected in the simulator (lander_core.faults spelling; "" none)
uint64 dropped_commands             # commands dropped by the drop-commands fault
uint64 frozen_states                # states published with frozen values by the freeze-state fault
