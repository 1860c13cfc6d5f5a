<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>quartercar_scenario</name>
  <version>0.1.0</version>
  <description>Scenarios and how they run: runner, composed container, offline runs, studies and sweeps.</description>
  <maintainer email="maintainers@quartercar.dev">quartercar maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>quartercar_plant</exec_depend>
  <exec_depend>quartercar_common</exec_depend>
  <exec_depend>quartercar_controller</exec_depend>
  <exec_depend>road_profile</exec_depend>
  <exec_depend>quartercar_recording</exec_depend>
  <exec_depend>quartercar_foxglove</exec_depend>
  <exec_depend>quartercar_analysis</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
