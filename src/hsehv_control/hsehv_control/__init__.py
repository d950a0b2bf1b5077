"""Active guide control of a high-speed elevator car (ROS-free library; the node is in ``nodes``)."""
