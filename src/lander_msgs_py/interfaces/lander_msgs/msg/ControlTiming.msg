# Timing of the controller, published on /lander/control/timing.
#
# After every control tick (event TIMER): when the tick was due, how late it ran and how many
# ticks were skipped before it (a timer that runs more than a period late drops the ticks it
# missed: those are the controller's deadline misses). In lockstep mode, where the controller
# answers each state instead of running a timer, one TIMER report follows each answer.
# On simulation time (mode fast) also after each state received (STATE), each /clock message
# with no tick due (CLOCK) and each guidance answer (PLAN): the simulator advances /clock only
# once these say the controller has done its work for the current instant.
# header.stamp: the controller's clock (ROS time: the wall clock, or simulation time on /clock).

uint8 EVENT_TIMER = 0
uint8 EVENT_STATE = 1
uint8 EVENT_CLOCK = 2
uint8 EVENT_PLAN = 3

std_msgs/Header header
uint8 event                             # EVENT_* above: what this report follows
string mode                             # realtime, fast or lockstep
uint32 episode                          # episode of the latest state received (0: none yet)
uint64 state_tick                       # simulator tick of the latest state received
uint64 command_tick                     # tick (ctrlCnt) of the latest command published in this episode (0: none)
float64 period_s                        # the control tick period, s
builtin_interfaces/Time due             # TIMER: when this tick was due (controller's clock)
float64 lateness_s                      # TIMER: start of the tick minus its due time, s
uint32 skipped                          # TIMER: ticks dropped since the previous tick (deadline misses)
builtin_interfaces/Time handled_until   # every tick due at or before this time has been handled
builtin_interfaces/Time next_due        # when the next tick is due
uint32 requests_sent                    # guidance requests sent in this episode
uint32 requests_answered                # of those, answered (successfully or not)
uint32 replans                          # re-plans that took over in this episode
uint32 replans_failed                   # re-plans that failed, came late or were refused (path kept)
