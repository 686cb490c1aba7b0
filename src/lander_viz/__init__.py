"""The flight where ROS users look: standard messages and a live Foxglove view.

- :mod:`lander_viz.scene`: the geometry of what is drawn (body, legs, pad, thrust and wrench
  arrows), odometry of the body frame and tracking errors, from the profile and the lander's own
  messages (numpy only: no rclpy, no message classes);
- :mod:`lander_viz.messages`: that geometry as ``nav_msgs``, ``geometry_msgs`` and
  ``visualization_msgs`` messages (message classes, no rclpy);
- :mod:`lander_viz.bridge_node`: the node that republishes the lander topics as those messages;
- :mod:`lander_viz.foxglove_node`: a Foxglove WebSocket server serving the graph's topics live.
"""

from lander_msgs_py import topics as _topics

#: The bridge's node name, and the topics it subscribes (a bringup waits until it does).
BRIDGE_NODE = "viz_bridge"
BRIDGE_INPUTS = (_topics.STATE, _topics.APPLIED, _topics.PATH, _topics.COMMAND, _topics.WRENCH)
