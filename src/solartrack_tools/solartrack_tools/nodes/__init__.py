"""rclpy node shells of solartrack_tools (the metrics node)."""
