"""ROS 2 nodes of hsehv_sim (thin wrappers around the library)."""
