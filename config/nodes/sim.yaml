# Parameters of the simulator node, the one home of their defaults (lander_sim.config.SimNodeConfig
# and SimConfig read them; a field left out is the value here). The scenario, profile and mode
# shared with the control node are in common.yaml.
/**:
  ros__parameters:
    # the node
    time_factor: 10.0             # fast mode: simulated seconds per wall-clock second
    gui: false                    # open pybullet's window
    frames_dir: ""                # write rendered PNG frames of each episode here; "": none
    frames_every: 4               # render one state of this many
    waiting_republish_s: 0.05     # lockstep: republish the held state this often (wall) until the first command
    # fast mode: /clock moves only once the controller's timing reports say it has done its work
    # for the current instant (lander_sim.fast_clock); false: free-running at time_factor, when
    # compute time and DDS latency count time_factor times over in simulation time
    fast_barrier: true
    barrier_deadline_s: 1.0       # fast mode: wall-clock wait for the controller before the clock moves on anyway (counted)
    service_deadline_s: 30.0      # fast mode: the same while a guidance request is outstanding
    # injected command age (lander_core.latency), lockstep and fast mode: "" (none), fixed:N,
    # dist:AGE=WEIGHT,... or markov:FROM>TO=WEIGHT,...; drawn from a generator seeded with
    # (latency_seed, episode)
    latency_model: ""
    latency_seed: 0
    # faults injected on purpose inside the graph (lander_core.faults; run_all.py --fault): ""
    # (none) or drop-commands:P[@TIME], delay-commands:D[@TIME], freeze-state:D[@TIME] joined by
    # ";"; drawn from a generator seeded with (fault_seed, episode)
    faults: ""
    fault_seed: 0
    # in flight (realtime and fast), no command from the controller for this long (sim time)
    # ends the episode COMMANDS_LOST; 0: never (the command timeout still cuts the thrust)
    command_loss_s: 1.0
    # the plant
    physics_hz: 240               # fixed physics step; a whole multiple of publish_hz
    publish_hz: 60                # one state message per tick (the paper's simCnt)
    command_timeout_s: 0.5        # thrust drops to zero this long (sim time) after the last command; 0 holds forever
    solver_iterations: 50         # contact solver iterations per physics step
    contact_friction: 0.3         # feet and body on the ground; below tan(deploy angle) so the feet can slide as the legs flex
    settle_hold_s: 0.25           # landed only if at rest on four legs this long
    rest_propellant_fraction: -1.0  # tank fill assumed for the ground height; -1: the planned reserve (1 - lambda)
    aero_enabled: true            # per-triangle wind forces (paper section 5.3)
    render_width_px: 640
    render_height_px: 480
    camera_distance_m: 18.0
    camera_yaw_deg: 35.0
    camera_pitch_deg: -20.0
