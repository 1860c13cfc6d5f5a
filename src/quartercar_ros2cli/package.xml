<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>quartercar_ros2cli</name>
  <version>0.1.0</version>
  <description>The `ros2` command's node, topic, param, bag and run verbs, where ros2cli is not installed.</description>
  <maintainer email="maintainers@quartercar.dev">quartercar maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rosidl_parser</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>quartercar_common</exec_depend>
  <exec_depend>quartercar_scenario</exec_depend>
  <exec_depend>quartercar_recording</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>quartercar_controller</test_depend>
  <test_depend>sensor_msgs</test_depend>
  <test_depend>std_msgs</test_depend>
  <test_depend>rosgraph_msgs</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
