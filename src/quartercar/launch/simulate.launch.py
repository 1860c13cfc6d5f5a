"""One run of `quartercar simulate` as a ROS 2 launch file, for a full ROS 2 install (launch, launch_ros and
robot_state_publisher: `ros-jazzy-ros-base` has them):

    ros2 launch quartercar simulate.launch.py [profile:=step] [controller:=pid] [mode:=lockstep|realtime]
        [duration:=10.0] [output:=RUN.mcap] [model:=quarter|half|full]

It starts the recorder, road(s), controller(s) and plant with the names and parameters `quartercar simulate` gives
them (quartercar_scenario.launching: Scenario.nodes(), one source for both), and robot_state_publisher for RViz.
The plant starts itself once every reader is matched; when its run is over the launch shuts down and the recorder
closes the file: `quartercar metrics RUN.mcap` then gives the metrics simulate would print.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

from quartercar_scenario.launching import ARGUMENTS, launch_nodes


def _parameter(value):
    # launch_ros reads a plain str parameter as YAML (a URDF, JSON metadata, '' would not survive): keep it a str.
    return ParameterValue(value, value_type=str) if isinstance(value, str) else value


def _nodes(context):
    specs = launch_nodes({name: context.launch_configurations[name] for name in ARGUMENTS})
    nodes = {spec.name: Node(package=spec.package, executable=spec.executable, name=spec.name, output="screen",
                             parameters=[{key: _parameter(value) for key, value in spec.parameters.items()}],
                             remappings=list(spec.remappings.items()))
             for spec in specs}
    over = RegisterEventHandler(OnProcessExit(target_action=nodes["plant"], on_exit=[
        EmitEvent(event=Shutdown(reason="the plant's run is over"))]))
    return [*nodes.values(), over]


def generate_launch_description():
    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value=default, description=description)
          for name, (default, description) in ARGUMENTS.items()),
        OpaqueFunction(function=_nodes),
    ])
