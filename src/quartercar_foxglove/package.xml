<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>quartercar_foxglove</name>
  <version>0.1.0</version>
  <description>Live view in Foxglove: a WebSocket bridge node (foxglove-sdk) serving the loop's topics as CDR with
    ros2msg schemas, sim time, the nodes' parameters and /tf from the URDF and the joint states.</description>
  <maintainer email="maintainers@quartercar.dev">quartercar maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>quartercar_common</exec_depend>
  <exec_depend>quartercar_recording</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>quartercar_plant</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
