"""rclpy node shells of solartrack_control (the controller node)."""
