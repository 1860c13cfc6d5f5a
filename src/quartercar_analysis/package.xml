<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>quartercar_analysis</name>
  <version>0.1.0</version>
  <description>Metrics, loop characteristics and reports for quartercar runs (no ROS imports).</description>
  <maintainer email="maintainers@quartercar.dev">quartercar maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>quartercar_common</exec_depend>
  <exec_depend>quartercar_plant</exec_depend>
  <exec_depend>quartercar_controller</exec_depend>
  <exec_depend>quartercar_recording</exec_depend>
  <exec_depend>road_profile</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
