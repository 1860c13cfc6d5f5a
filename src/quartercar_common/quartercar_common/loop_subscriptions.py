"""Subscriptions to the loop's stamped messages whose callbacks get plain fields, not messages.

Across processes every loop node takes its messages from its readers itself (polling.py: busy-polled
in lockstep, from a wait set otherwise), so it subscribes raw and decodes the CDR with ``struct``
(cdr.read_joint_state: a fraction of what rclpy takes to build the Python message, docs/performance.md).
In a composed run the loop publisher hands the fields over as it was given them, with no message in
between (intra_process.py). A typed subscription (raw False outside a composed run, for an executor that
cannot serve raw ones, as rclpy's EventsExecutor) gets the same fields. Bytes in another encoding (a
big-endian publisher) fall back to rclpy's deserializer.
"""
from __future__ import annotations

from collections.abc import Callable

from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from quartercar_common import cdr, contract, intra_process
from quartercar_common.cdr import JointStateFields


def joint_state_fields(msg: JointState) -> JointStateFields:
    # No copies: a publisher that reuses its message assigns new arrays to it, it does not change them.
    return JointStateFields(contract.stamp_to_ns(msg.header.stamp), msg.name, msg.position, msg.velocity, msg.effort)


def _decode_joint_state(data: bytes) -> JointStateFields:
    try:
        return cdr.read_joint_state(data)
    except ValueError:
        return joint_state_fields(deserialize_message(data, JointState))


def _decode_clock(data: bytes) -> int:
    try:
        return cdr.read_clock(data)
    except ValueError:
        return contract.stamp_to_ns(deserialize_message(data, Clock).clock)


def create_joint_state_subscription(node, topic: str, callback: Callable[[JointStateFields], None], qos,
                                    raw: bool, callback_group=None):
    """callback(JointStateFields) for every JointState on topic; raw: decode the CDR ourselves (callback_group:
    a raw subscription's, polling.SelfTakenGroup for one the node takes itself)."""
    if raw:
        return node.create_subscription(JointState, topic, lambda data: callback(_decode_joint_state(data)),
                                        qos, raw=True, callback_group=callback_group)
    if intra_process.active():
        return intra_process.create_subscription(node, JointState, topic, callback, qos, values=True)
    return node.create_subscription(JointState, topic, lambda msg: callback(joint_state_fields(msg)), qos)


def create_clock_subscription(node, topic: str, callback: Callable[[int], None], qos, raw: bool):
    """callback(time in ns) for every rosgraph_msgs/Clock on topic."""
    if raw:
        return node.create_subscription(Clock, topic, lambda data: callback(_decode_clock(data)), qos, raw=True)
    if intra_process.active():
        return intra_process.create_subscription(node, Clock, topic, callback, qos, values=True)
    return node.create_subscription(Clock, topic, lambda msg: callback(contract.stamp_to_ns(msg.clock)), qos)
