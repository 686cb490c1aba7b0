# Parameters shared by the simulator and control nodes of one run (both declare this file and
# their own; lander_msgs_py.params.run_choice reads these four).
/**:
  ros__parameters:
    scenario: ""                  # scenario name or path; "": the default scenario (lander_core.scenario.DEFAULT_SCENARIO)
    profile: ""                   # vehicle profile name or path; "": the scenario's, else the default profile (lander_core.profile.DEFAULT_PROFILE)
    mode: realtime                # realtime (wall-clock timers), fast (simulation time on /clock) or lockstep
    time_of_flight: scenario      # the guidance's t_f: scenario (the file's), searched (the fuel-optimal one) or paper (the scenario's paper.t_f_guidance_s)
    gnc: paper                    # GNC selection, a name in config/gnc/ or a path: paper (the default) or improved (lander_control.gnc)
