# Parameters of the bridge node (lander_viz.bridge_node; lander_viz.scene.ViewConfig mirrors
# these). The scenario and profile it draws come from common.yaml, like the simulator's.
/**:
  ros__parameters:
    max_rate_hz: 30.0             # each output stream at most this often (wall clock); 0: every input message
    thrust_arrow_m: 2.0           # length of a thruster's arrow at its maximum thrust rho_2, m
    force_arrow_m: 3.0            # length of the desired-force arrow at the guidance's largest total thrust, m
    torque_arrow_m: 2.0           # length of the desired-torque arrow at rho_2 times the body radius, m
    arrow_diameter_m: 0.12        # shaft diameter of every arrow, m
    body_alpha: 0.45              # opacity of the body mesh (the wrench arrows start inside it)
