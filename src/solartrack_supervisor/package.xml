<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>solartrack_supervisor</name>
  <version>0.1.0</version>
  <description>
    The supervisor: modes (TRACK, STOW, MANUAL, FAULT), its plans and their trajectory shaping,
    and its node with the set_mode, goto and reset services.
  </description>
  <maintainer email="solartrack-maintainers@example.org">solartrack maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Python libraries (rosdep keys; the -pip keys and python3-zstandard are defined in
       requirements/rosdep.yaml of the workspace). -->
  <exec_depend>python3-numpy</exec_depend>

  <!-- The workspace packages it uses. -->
  <exec_depend>solartrack_core</exec_depend>
  <exec_depend>solartrack_cli</exec_depend>
  <exec_depend>solartrack_ephemeris</exec_depend>
  <exec_depend>solartrack_bag</exec_depend>

  <!-- The rclpy node shell. -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>solartrack_msgs</exec_depend>
  <exec_depend>solartrack_node</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
