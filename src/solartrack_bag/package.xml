<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>solartrack_bag</name>
  <version>0.1.0</version>
  <description>
    rosbag2-compatible MCAP bags without rosbag2: writer, reader and CDR codec; the recorder and player nodes.
  </description>
  <maintainer email="solartrack-maintainers@example.org">solartrack maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Python libraries (rosdep keys; the -pip keys and python3-zstandard are defined in
       requirements/rosdep.yaml of the workspace). -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- rosbags: the writer's RIHS01 type hashes, and the player's sqlite3 bags. -->
  <exec_depend>python3-rosbags-pip</exec_depend>

  <!-- The rclpy node shells. -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>solartrack_msgs</exec_depend>
  <exec_depend>solartrack_node</exec_depend>

  <test_depend>python3-mcap-ros2-support-pip</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
