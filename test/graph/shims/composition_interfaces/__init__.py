"""
Stand-in for ROS 2's composition_interfaces, for the launch tests only.

launch_ros imports ``composition_interfaces.srv`` at package import time (for its
LoadComposableNodes action), and that interface package is not on PyPI, so on a PyPI-only
machine ``ros2 launch`` of any file using ``launch_ros.actions.Node`` fails on the import. The
solartrack launch files use no composable nodes; this module only lets the real launch_ros
import. It is put on PYTHONPATH by test/graph/ros2cli.py when composition_interfaces is
missing, never installed, and nothing here is called.
"""
