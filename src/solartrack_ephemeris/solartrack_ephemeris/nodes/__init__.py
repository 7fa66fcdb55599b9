"""rclpy node shells of solartrack_ephemeris (the sun reference node)."""
