"""The composed runs' in-process bus: typed readers get the message, raw readers (a composed recorder)
get CDR that rclpy reads back as that message, and a publisher packs only when someone wants bytes."""
import pytest
import rclpy
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64

from quartercar_common import contract, intra_process
from quartercar_common.loop_publishers import ClockPublisher, ImuPublisher, JointStatePublisher


@pytest.fixture
def node():
    own = not rclpy.ok()
    if own:
        rclpy.init()
    intra_process.enable()
    n = rclpy.create_node("intra_process_test")
    yield n
    intra_process.disable()
    n.destroy_node()
    if own:
        rclpy.shutdown()


def subscribe(node, msg_type, topic, raw):
    got = []
    sub = intra_process.create_subscription(node, msg_type, topic, got.append, contract.loop_qos(), raw=raw)
    return sub, got


def test_raw_readers_get_rclpys_bytes_typed_readers_the_message(node):
    qos = contract.loop_qos()
    publishers = [
        (JointStatePublisher(node, "/t/state", qos, ["body", "wheel"], 2, 2, 2), JointState,
         (1_500_000_000, [0.1, -0.2], [1.5, 2.5], [800.0, -800.0])),
        (ImuPublisher(node, "/t/imu", qos, frame_id="body"), Imu, (2_000_000, (0.0, 0.0, 0.0), (0.0, 0.0, 9.9))),
        (ClockPublisher(node, "/t/clock", qos), Clock, (7_000_000,)),
    ]
    for publisher, msg_type, args in publishers:
        _, typed = subscribe(node, msg_type, publisher.topic_name, raw=False)
        _, raw = subscribe(node, msg_type, publisher.topic_name, raw=True)
        publisher.publish(*args)
        assert len(typed) == len(raw) == 1, publisher.topic_name
        assert isinstance(typed[0], msg_type)
        # The packer's bytes: rclpy's, except that its padding bytes are zeros, not whatever was in memory.
        assert deserialize_message(raw[0], msg_type) == typed[0], publisher.topic_name
        assert len(raw[0]) == len(serialize_message(typed[0]))


def test_without_cdr_from_the_publisher_the_bus_serializes(node):
    publisher = intra_process.create_publisher(node, Float64, "/t/plain", contract.loop_qos())
    _, raw = subscribe(node, Float64, "/t/plain", raw=True)
    publisher.publish(Float64(data=2.5))
    assert raw == [serialize_message(Float64(data=2.5))]


def test_bytes_are_asked_for_only_while_a_raw_reader_is_there(node):
    publisher = intra_process.create_publisher(node, Float64, "/t/count", contract.loop_qos())
    subscribe(node, Float64, "/t/count", raw=False)
    assert not publisher.needs_cdr
    sub, _ = subscribe(node, Float64, "/t/count", raw=True)
    assert publisher.needs_cdr
    intra_process.destroy_subscription(node, sub)
    assert not publisher.needs_cdr
