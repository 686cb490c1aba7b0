# Parameters of the Foxglove server node (lander_viz.foxglove_node; FoxgloveConfig mirrors these).
# One more, a string array, defaults to the graph's topic list (lander_msgs_py.topics): topics.
/**:
  ros__parameters:
    host: 127.0.0.1               # address the WebSocket server binds; 127.0.0.1 serves this machine only
    port: 8765                    # TCP port (Foxglove's default); 0: any free port
