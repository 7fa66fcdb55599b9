<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>solartrack_bringup</name>
  <version>0.1.0</version>
  <description>
    The solartrack graph, described once: its plan (which nodes, parameters and topics), the
    `solartrack up` launcher, and the launch and parameter files (the sun reference, the
    simulated plant or the STM32 bridge, the controller, the metrics node, the supervisor and
    the recorder).
  </description>
  <maintainer email="solartrack-maintainers@example.org">solartrack maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>solartrack_bag</exec_depend>
  <exec_depend>solartrack_control</exec_depend>
  <exec_depend>solartrack_ephemeris</exec_depend>
  <exec_depend>solartrack_sim</exec_depend>
  <exec_depend>solartrack_cli</exec_depend>
  <exec_depend>solartrack_engine</exec_depend>
  <exec_depend>solartrack_node</exec_depend>
  <exec_depend>solartrack_supervisor</exec_depend>
  <exec_depend>rclpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
