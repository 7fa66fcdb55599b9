"""rclpy node shell of the supervisor and its message glue."""
