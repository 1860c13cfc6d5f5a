#!/usr/bin/env python3
"""A user's suspension controller that knows only quartercar's public topics: F = -kp * x1.

In:  /plant/joint_states (sensor_msgs/JointState): joint "body" is the body displacement x1 in m.
Out: /actuator/force (std_msgs/Float64): the actuator force in N, + pushes the body up.

With kp = 2044 N/m (the default) it is the report's P controller. Run it by hand beside the other nodes
(`python3 body_spring_controller.py`), or let quartercar start it on the run's domain and clock:

    quartercar simulate --controller-command "python3 examples/user_controller/body_spring_controller.py"
"""
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64


class BodySpringController(Node):

    def __init__(self):
        super().__init__("body_spring_controller")
        self.kp = self.declare_parameter("kp", 2044.0).value  # N/m
        self.add_on_set_parameters_callback(self.on_set)
        self.publisher = self.create_publisher(Float64, "/actuator/force", 10)
        self.create_subscription(JointState, "/plant/joint_states", self.on_state, 10)

    def on_set(self, parameters):
        from rcl_interfaces.msg import SetParametersResult

        for parameter in parameters:
            if parameter.name == "kp":
                if not isinstance(parameter.value, float) or parameter.value < 0:
                    return SetParametersResult(successful=False, reason="kp must be a float >= 0 (N/m)")
                self.kp = parameter.value
        return SetParametersResult(successful=True)

    def on_state(self, msg: JointState) -> None:
        body_displacement = msg.position[msg.name.index("body")]
        self.publisher.publish(Float64(data=-self.kp * body_displacement))


def main():
    rclpy.init()  # takes --ros-args from the command line: quartercar names the node and sets use_sim_time
    node = BodySpringController()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
