"""The lockstep receive path (quartercar_common.polling) and the shared /clock reader (drive_sim_clock)."""
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.parameter import Parameter  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from quartercar_common import contract, polling  # noqa: E402
from quartercar_common.node_support import drive_sim_clock  # noqa: E402


@pytest.fixture
def context():
    own = not rclpy.ok()
    if own:
        rclpy.init()
    yield
    if own:
        rclpy.shutdown()


def make_node(name, sim_time: bool):
    return rclpy.create_node(name, parameter_overrides=[Parameter("use_sim_time", value=sim_time)])


def wait_matched(publisher, timeout_s=10.0):
    deadline = time.monotonic() + timeout_s
    while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.2)


def test_the_poller_serves_the_time_source_first_and_times_out_when_idle(context):
    node, peer = make_node("polled", True), rclpy.create_node("peer")
    try:
        seen = []  # (what, the node's clock when the callback ran)
        now = lambda: node.get_clock().now().nanoseconds
        node.create_subscription(Clock, contract.CLOCK, lambda m: seen.append(("answer", now())),
                                 contract.loop_qos())
        node.create_subscription(Float64, "/polling_test/x", lambda m: seen.append(("x", now())),
                                 contract.loop_qos())
        clock_pub = peer.create_publisher(Clock, contract.CLOCK, contract.loop_qos())
        x_pub = peer.create_publisher(Float64, "/polling_test/x", contract.loop_qos())
        wait_matched(clock_pub)
        wait_matched(x_pub)
        poller = polling.Poller(node.subscriptions)
        assert len(poller._readers) == 3  # rclpy's TimeSource reader of /clock and our two
        tick = Clock()
        tick.clock.nanosec = 5_000_000
        clock_pub.publish(tick)
        x_pub.publish(Float64(data=2.5))
        time.sleep(0.2)  # both are waiting in their readers before the first poll
        assert poller.poll(lambda: len(seen) == 2 and now() == 5_000_000, 5.0)
        # The TimeSource ran first: our callbacks already saw the step's sim time.
        assert sorted(seen) == [("answer", 5_000_000), ("x", 5_000_000)]
        started = time.perf_counter()
        assert not poller.poll(lambda: False, 0.05)  # nothing more: gives up after its window
        assert 0.05 <= time.perf_counter() - started < 1.0
        node.set_parameters([Parameter("use_sim_time", value=False)])  # destroys the TimeSource's reader
        assert poller.take_ready() == 0 and len(poller._readers) == 2  # dropped, not a crash
    finally:
        node.destroy_node()
        peer.destroy_node()


def test_spin_polling_serves_messages_and_parameter_requests_while_it_polls(context):
    from rcl_interfaces.srv import SetParameters

    node, peer = make_node("spun", True), rclpy.create_node("feeder")
    node.declare_parameter("gain", 1.0)
    try:
        got = []
        node.create_subscription(Float64, "/polling_test/y", lambda m: got.append(m.data), contract.loop_qos())
        pub = peer.create_publisher(Float64, "/polling_test/y", contract.loop_qos())
        client = peer.create_client(SetParameters, "/spun/set_parameters")
        wait_matched(pub)
        assert client.wait_for_service(timeout_sec=10)
        future = client.call_async(SetParameters.Request(parameters=[Parameter("gain", value=2.0).to_parameter_msg()]))
        deadline = time.monotonic() + 10
        sent = [0]

        def stop():  # feed a message every loop turn, as a lockstep peer would, until both are done
            if sent[0] < 2000:
                pub.publish(Float64(data=float(sent[0])))
                sent[0] += 1
            rclpy.spin_once(peer, timeout_sec=0)
            return (len(got) == 2000 and future.done()) or time.monotonic() > deadline
        polling.spin_polling(node, stop)
        assert got == [float(i) for i in range(2000)]
        assert future.done() and future.result().results[0].successful
        assert node.get_parameter("gain").value == 2.0
    finally:
        node.destroy_node()
        peer.destroy_node()


def test_drive_sim_clock_replaces_the_time_source_reader(context):
    node = make_node("clocked", True)
    try:
        assert [s.topic_name for s in node.subscriptions] == [contract.CLOCK]
        set_time = drive_sim_clock(node)
        assert list(node.subscriptions) == []  # rclpy's TimeSource reader is gone
        set_time(1_234_000_000)
        assert node.get_clock().now().nanoseconds == 1_234_000_000
        wall = make_node("walled", False)
        assert drive_sim_clock(wall) is None  # on wall time there is nothing to drive
        wall.destroy_node()
    finally:
        node.destroy_node()


def test_drive_sim_clock_every_ns_sets_the_clock_at_that_pace(context):
    node = make_node("coarse", True)
    try:
        set_time = drive_sim_clock(node, every_ns=10_000_000)
        now = lambda: node.get_clock().now().nanoseconds
        set_time(0)
        set_time(9_000_000)
        assert now() == 0                   # 9 ms after the last setting: skipped
        set_time(10_000_000)
        assert now() == 10_000_000
        set_time(5_000_000)                 # time went back (a new run): set at once
        assert now() == 5_000_000
    finally:
        node.destroy_node()
