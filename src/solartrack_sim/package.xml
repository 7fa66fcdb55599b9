<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>solartrack_sim</name>
  <version>0.1.0</version>
  <description>
    Simulation of the two-axis azimuth/elevation solar tracker: the plant of Eq. (38) of Palomino-
    Resendiz et al. 2021 (doi:10.3390/math9222871), actuators, encoders, disturbances and the
    energy model; the plant node and the serial bridge to the STM32 test bed.
  </description>
  <maintainer email="solartrack-maintainers@example.org">solartrack maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Python libraries (rosdep keys; the -pip keys and python3-zstandard are defined in
       requirements/rosdep.yaml of the workspace). -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>

  <!-- The rclpy node shells. -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>solartrack_core</exec_depend>
  <exec_depend>solartrack_msgs</exec_depend>
  <exec_depend>solartrack_ephemeris</exec_depend>
  <exec_depend>solartrack_bag</exec_depend>
  <exec_depend>solartrack_node</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-serial</exec_depend>
  <exec_depend>python3-cobs-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
