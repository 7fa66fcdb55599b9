<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>solartrack_node</name>
  <version>0.1.0</version>
  <description>
    The shell every solartrack rclpy node is built on: parameters declared from specs with
    descriptors and one-line errors, diagnostics, QoS profiles, timing statistics, and
    a main() with clean shutdown on SIGINT and SIGTERM.
  </description>
  <maintainer email="solartrack-maintainers@example.org">solartrack maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>

  <exec_depend>solartrack_core</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
