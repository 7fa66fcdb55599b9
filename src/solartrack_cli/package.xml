<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>solartrack_cli</name>
  <version>0.1.0</version>
  <description>
    The `solartrack` umbrella command (its subcommands live in the packages that do the
    work, found by module name) and what they share: argument errors and output directories.
  </description>
  <maintainer email="solartrack-maintainers@example.org">solartrack maintainers</maintainer>
  <license>Apache-2.0</license>


  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
