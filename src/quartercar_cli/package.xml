<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>quartercar_cli</name>
  <version>0.1.0</version>
  <description>The quartercar command line (simulate, metrics, ...) and a ros2 subset where ros2cli is absent.</description>
  <maintainer email="maintainers@quartercar.dev">quartercar maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>quartercar_plant</exec_depend>
  <exec_depend>quartercar_common</exec_depend>
  <exec_depend>quartercar_plant</exec_depend>
  <exec_depend>quartercar_controller</exec_depend>
  <exec_depend>road_profile</exec_depend>
  <exec_depend>quartercar_recording</exec_depend>
  <exec_depend>quartercar_analysis</exec_depend>
  <exec_depend>quartercar_scenario</exec_depend>
  <exec_depend>quartercar_ros2cli</exec_depend>
  <exec_depend>quartercar_foxglove</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
