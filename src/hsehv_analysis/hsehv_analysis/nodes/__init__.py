"""rclpy nodes of hsehv_analysis (thin wrappers around the library)."""
