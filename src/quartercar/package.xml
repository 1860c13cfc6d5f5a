<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>quartercar</name>
  <version>0.1.0</version>
  <description>The Python API: quartercar.simulate() on any engine, quartercar.load() of a recording.</description>
  <maintainer email="maintainers@quartercar.dev">quartercar maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>quartercar_common</exec_depend>
  <exec_depend>quartercar_scenario</exec_depend>
  <exec_depend>quartercar_analysis</exec_depend>
  <!-- launch/simulate.launch.py only: a full ROS install has them, the PyPI wheels do not -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
