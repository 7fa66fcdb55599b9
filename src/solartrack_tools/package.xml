<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>solartrack_tools</name>
  <version>0.1.0</version>
  <description>
    Deprecated: the old `ros2 run solartrack_tools metrics|supervisor|solartrack` names, kept for
    one release; each prints a deprecation line and runs the new executable.
  </description>
  <maintainer email="solartrack-maintainers@example.org">solartrack maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- The packages whose executables the old names run. -->
  <exec_depend>solartrack_cli</exec_depend>
  <exec_depend>solartrack_engine</exec_depend>
  <exec_depend>solartrack_supervisor</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
