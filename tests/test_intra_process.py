"""The composed runs' in-process bus: typed readers get the message, raw readers (a composed recorder)
get CDR that rclpy reads back as that message, the loop's own readers get the numbers, and a publisher
builds each form only when someone wants it."""
import pytest
import rclpy
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64

from quartercar_common import contract, intra_process
from quartercar_common.cdr import JointStateFields
from quartercar_common.loop_publishers import ClockPublisher, Float64Publisher, ImuPublisher, JointStatePublisher
from quartercar_common.loop_subscriptions import (
    create_clock_subscription,
    create_joint_state_subscription,
    joint_state_fields,
)


@pytest.fixture
def node(rclpy_initialised):
    intra_process.enable()
    n = rclpy.create_node("intra_process_test")
    yield n
    intra_process.disable()
    n.destroy_node()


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


def test_the_loops_own_readers_get_the_numbers_and_no_message_is_built(node):
    qos = contract.loop_qos()
    state_pub = JointStatePublisher(node, "/t/values_state", qos, ["body", "wheel"], 2, 2, 2)
    force_pub = JointStatePublisher(node, "/t/values_force", qos, ["pid"], 0, 0, 1)  # lengths 0: stay empty
    clock_pub = ClockPublisher(node, "/t/values_clock", qos)
    plain_pub = Float64Publisher(node, "/t/values_plain", qos)
    states, forces, times, plains = [], [], [], []
    create_joint_state_subscription(node, state_pub.topic_name, states.append, qos, raw=False)
    create_joint_state_subscription(node, force_pub.topic_name, forces.append, qos, raw=False)
    create_clock_subscription(node, clock_pub.topic_name, times.append, qos, raw=False)
    intra_process.create_subscription(node, Float64, plain_pub.topic_name, plains.append, qos, values=True)
    for publisher in (state_pub, force_pub, clock_pub, plain_pub):
        assert publisher.publisher.needs_values
        assert not publisher.publisher.needs_message and not publisher.publisher.needs_cdr

    state_pub.publish(1_500_000_000, [0.1, -0.2], [1.5, 2.5], [800.0, -800.0])
    force_pub.publish(1_500_000_000, [9.0], [9.0], (-250.0,))
    clock_pub.publish(7_000_000)
    plain_pub.publish(3)
    assert states == [JointStateFields(1_500_000_000, ("body", "wheel"), [0.1, -0.2], [1.5, 2.5], [800.0, -800.0])]
    assert forces == [JointStateFields(1_500_000_000, ("pid",), (), (), (-250.0,))]
    assert times == [7_000_000] and type(times[0]) is int
    assert plains == [3.0] and type(plains[0]) is float
    # Nothing typed subscribed, so the reused message was never filled.
    assert state_pub._msg.header.stamp.sec == 0 and list(state_pub._msg.position) == []


def test_a_typed_reader_next_to_a_values_reader_gets_the_same_sample(node):
    qos = contract.loop_qos()
    publisher = JointStatePublisher(node, "/t/both", qos, ["body", "wheel"], 2, 2, 2)
    fields = []
    create_joint_state_subscription(node, publisher.topic_name, fields.append, qos, raw=False)
    _, typed = subscribe(node, JointState, publisher.topic_name, raw=False)
    assert publisher.publisher.needs_message and publisher.publisher.needs_values
    publisher.publish(2_000_000_001, [0.1, -0.2], [1.5, 2.5], [800.0, -800.0])
    assert len(typed) == len(fields) == 1
    from_message = joint_state_fields(typed[0])
    assert from_message.stamp_ns == fields[0].stamp_ns == 2_000_000_001
    for a, b in zip(from_message[1:], fields[0][1:]):
        assert list(a) == list(b)


def test_values_readers_need_a_loop_publisher_and_the_bus(node):
    publisher = intra_process.create_publisher(node, Float64, "/t/generic", contract.loop_qos())
    intra_process.create_subscription(node, Float64, "/t/generic", lambda value: None, contract.loop_qos(),
                                      values=True)
    with pytest.raises(TypeError, match="needs a loop publisher"):
        publisher.publish(Float64(data=1.0))
    intra_process.disable()
    with pytest.raises(ValueError, match="only in a composed run"):
        intra_process.create_subscription(node, Float64, "/t/generic", lambda value: None, contract.loop_qos(),
                                          values=True)
