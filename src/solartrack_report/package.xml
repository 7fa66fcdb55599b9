<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>solartrack_report</name>
  <version>0.1.0</version>
  <description>
    The comparison report (`solartrack compare`): the paper's figures, the metrics table and
    the pages, built from bags.
  </description>
  <maintainer email="solartrack-maintainers@example.org">solartrack maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Python libraries (rosdep keys; the -pip keys and python3-zstandard are defined in
       requirements/rosdep.yaml of the workspace). -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <!-- The workspace packages it uses. -->
  <exec_depend>solartrack_cli</exec_depend>
  <exec_depend>solartrack_bag</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
