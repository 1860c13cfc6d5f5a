"""The common shape of a controller node: plant state in, force out.

Each answer is published twice: on /actuator/force (std_msgs/Float64, the
public contract) and on /actuator/force_stamped with the stamp of the state
it answers, which is how the lockstep plant ties it to its step.
"""
from __future__ import annotations

from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from quartercar_common import contract


class ControllerNode(Node):
    def __init__(self, node_name: str):
        super().__init__(node_name)
        qos = contract.loop_qos()
        self.force_pub = self.create_publisher(Float64, contract.ACTUATOR_FORCE, qos)
        self.stamped_pub = self.create_publisher(JointState, contract.ACTUATOR_FORCE_STAMPED, qos)
        self.force_msg = Float64()
        self.stamped_msg = JointState(name=[contract.ACTUATOR_JOINT])
        self.create_subscription(JointState, contract.PLANT_JOINT_STATES, self._on_state, qos)

    def compute(self, body_displacement: float, wheel_displacement: float, state: JointState) -> float:
        raise NotImplementedError

    def _on_state(self, state: JointState) -> None:
        force = self.compute(state.position[0], state.position[1], state)
        self.stamped_msg.header.stamp = state.header.stamp
        self.stamped_msg.effort = [force]
        self.stamped_pub.publish(self.stamped_msg)
        self.force_msg.data = force
        self.force_pub.publish(self.force_msg)
