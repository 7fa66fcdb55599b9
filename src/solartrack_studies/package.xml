<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>solartrack_studies</name>
  <version>0.1.0</version>
  <description>
    Studies on Dask (`solartrack sweep`): many offline engine runs from one spec, a Parquet
    results table, Pareto fronts and sensitivities. The only package that needs dask and pyarrow.
  </description>
  <maintainer email="solartrack-maintainers@example.org">solartrack maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Python libraries (rosdep keys; the -pip keys and python3-zstandard are defined in
       requirements/rosdep.yaml of the workspace). -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-pandas</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-dask-distributed-pip</exec_depend>
  <exec_depend>python3-pyarrow-pip</exec_depend>

  <!-- The workspace packages it uses. -->
  <exec_depend>solartrack_cli</exec_depend>
  <exec_depend>solartrack_engine</exec_depend>
  <exec_depend>solartrack_ephemeris</exec_depend>
  <exec_depend>solartrack_control</exec_depend>
  <exec_depend>solartrack_sim</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
