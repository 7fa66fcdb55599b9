"""rclpy node shells of solartrack_bag (the recorder node)."""
