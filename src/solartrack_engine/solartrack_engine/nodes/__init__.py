"""rclpy node shells of solartrack_engine (the metrics node)."""
