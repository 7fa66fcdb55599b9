"""rclpy node shells of solartrack_sim (the simulated plant; the STM32 bridge later)."""
