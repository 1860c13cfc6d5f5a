"""The receive paths across processes (quartercar_common.polling) and the shared /clock reader (drive_sim_clock)."""
import time
import types

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from quartercar_common import contract, polling  # noqa: E402
from quartercar_common.node_support import drive_sim_clock  # noqa: E402


@pytest.fixture
def context(rclpy_initialised):
    return rclpy_initialised


def make_node(name, sim_time: bool):
    return rclpy.create_node(name, parameter_overrides=[Parameter("use_sim_time", value=sim_time)])


def wait_matched(publisher, subscriptions, timeout_s=10.0):
    """Until the publisher has matched every one of the subscriptions and each of them the publisher: matching
    is per direction, and what is sent before the reader's side knows the writer can be lost."""
    deadline = time.monotonic() + timeout_s
    matched = lambda: (publisher.get_subscription_count() >= len(subscriptions)
                       and all(s.get_publisher_count() >= 1 for s in subscriptions))
    while not matched() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert matched(), publisher.topic_name


def wait_until_waiting(node, subscriptions, timeout_s=10.0):
    """Until each subscription has a message waiting in its reader: a wait set on it alone, which takes nothing."""
    for subscription in subscriptions:
        wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, node.context.handle)
        wait_set.add_subscription(subscription.handle)
        wait_set.wait(int(timeout_s * 1e9))
        assert wait_set.get_ready_entities("subscription"), subscription.topic_name


def test_the_poller_serves_the_time_source_first_and_times_out_when_idle(context, monkeypatch):
    node, peer = make_node("polled", True), rclpy.create_node("peer")
    try:
        seen = []  # (what, the node's clock when the callback ran)
        now = lambda: node.get_clock().now().nanoseconds
        node.create_subscription(Clock, contract.CLOCK, lambda m: seen.append(("answer", now())),
                                 contract.loop_qos())
        x_sub = node.create_subscription(Float64, "/polling_test/x", lambda m: seen.append(("x", now())),
                                         contract.loop_qos())
        clock_pub = peer.create_publisher(Clock, contract.CLOCK, contract.loop_qos())
        x_pub = peer.create_publisher(Float64, "/polling_test/x", contract.loop_qos())
        clock_subs = [s for s in node.subscriptions if s.topic_name == contract.CLOCK]
        assert len(clock_subs) == 2  # rclpy's TimeSource reader of /clock and ours
        wait_matched(clock_pub, clock_subs)
        wait_matched(x_pub, [x_sub])
        poller = polling.Poller(node.subscriptions)
        assert len(poller._readers) == 3  # rclpy's TimeSource reader of /clock and our two
        tick = Clock()
        tick.clock.nanosec = 5_000_000
        clock_pub.publish(tick)
        x_pub.publish(Float64(data=2.5))
        wait_until_waiting(node, [*clock_subs, x_sub])  # both are waiting in their readers before the first poll
        assert poller.poll(lambda: len(seen) == 2 and now() == 5_000_000, 5.0)
        # The TimeSource ran first: our callbacks already saw the step's sim time.
        assert sorted(seen) == [("answer", 5_000_000), ("x", 5_000_000)]
        # Nothing more: it gives up after its window, yielding the core on each empty poll. On a clock that each
        # yield advances by 0.125 s, a 0.5 s window is 4 empty polls.
        clock = types.SimpleNamespace(now=0.0, yields=0)

        def sched_yield():
            clock.now += 0.125
            clock.yields += 1
        monkeypatch.setattr(polling, "time", types.SimpleNamespace(perf_counter=lambda: clock.now))
        monkeypatch.setattr(polling, "os", types.SimpleNamespace(sched_yield=sched_yield))
        assert not poller.poll(lambda: False, 0.5)
        assert (clock.yields, clock.now) == (4, 0.5)
        monkeypatch.undo()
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
        y_sub = node.create_subscription(Float64, "/polling_test/y", lambda m: got.append(m.data), contract.loop_qos())
        pub = peer.create_publisher(Float64, "/polling_test/y", contract.loop_qos())
        client = peer.create_client(SetParameters, "/spun/set_parameters")
        wait_matched(pub, [y_sub])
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


def test_poller_wait_blocks_until_a_message_and_takes_every_one_waiting(context):
    node, peer = make_node("waiting", False), rclpy.create_node("sender")
    try:
        got = []
        z_sub = node.create_subscription(Float64, "/polling_test/z", lambda m: got.append(m.data), contract.loop_qos())
        pub = peer.create_publisher(Float64, "/polling_test/z", contract.loop_qos())
        wait_matched(pub, [z_sub])
        poller = polling.Poller(node.subscriptions, node.context)
        poller.wait(0.05)  # nothing sent: it times out and takes nothing
        assert got == []
        for value in (1.0, 2.0, 3.0):
            pub.publish(Float64(data=value))
        wait_until_waiting(node, [z_sub])
        started = time.monotonic()
        poller.wait(30.0)  # returns with what waits, not after 30 s
        assert got == [1.0, 2.0, 3.0] and time.monotonic() - started < 10.0
        assert polling.Poller([], node.context).empty
    finally:
        node.destroy_node()
        peer.destroy_node()


def until(predicate, timeout_s=10.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while not predicate() and time.monotonic() < deadline:
        time.sleep(0.001)
    return predicate()


def test_pending_work_sees_requests_messages_and_due_timers_and_not_what_a_poller_takes(context):
    from rcl_interfaces.srv import GetParameters

    node, peer = make_node("pending", False), rclpy.create_node("asker")
    try:
        pending = polling.PendingWork(node)
        assert not pending.ready()  # a fresh node: its parameter services have no request
        client = peer.create_client(GetParameters, "/pending/get_parameters")
        assert client.wait_for_service(timeout_sec=10)
        future = client.call_async(GetParameters.Request(names=["use_sim_time"]))
        assert until(pending.ready), "a parameter request was not seen"
        executor = rclpy.executors.SingleThreadedExecutor()
        executor.add_node(node)
        serve = lambda: executor.spin_once(timeout_sec=0.0) or not pending.ready()  # noqa: E731
        assert until(serve)  # a spin may first take the executor's own wake-up
        assert until(lambda: (rclpy.spin_once(peer, timeout_sec=0) or future.done()))
        assert future.result().values[0].bool_value is False

        taken_group = polling.SelfTakenGroup(taken=True)
        served = node.create_subscription(Float64, "/pending_test/served", lambda m: None, contract.loop_qos())
        taken = node.create_subscription(Float64, "/pending_test/taken", lambda m: None, contract.loop_qos(),
                                         callback_group=taken_group)
        taken_pub = peer.create_publisher(Float64, "/pending_test/taken", contract.loop_qos())
        served_pub = peer.create_publisher(Float64, "/pending_test/served", contract.loop_qos())
        wait_matched(taken_pub, [taken])
        taken_pub.publish(Float64(data=1.0))
        wait_until_waiting(node, [taken])
        assert not pending.ready()  # a Poller's to take, not the executor's
        wait_matched(served_pub, [served])
        served_pub.publish(Float64(data=2.0))
        wait_until_waiting(node, [served])
        assert pending.ready()
        assert until(serve)

        node.create_timer(0.01, lambda: None)
        assert until(pending.ready), "a due timer was not seen"
        executor.remove_node(node)
    finally:
        node.destroy_node()
        peer.destroy_node()


def test_a_poller_that_checks_origins_loads_the_bindings_when_it_is_built(context, monkeypatch):
    from quartercar_common import sample_origin

    node = make_node("origins", False)
    try:
        node.create_subscription(Float64, "/polling_test/origin", lambda data: None, contract.loop_qos(), raw=True)
        monkeypatch.setattr(sample_origin, "_rcl", None)
        polling.Poller(node.subscriptions, node.context)
        assert sample_origin._rcl is None  # nothing to check: nothing loaded
        polling.Poller(node.subscriptions, node.context, admits=lambda topic, gid: True)
        assert sample_origin._rcl is not None  # not left to the first take, within a step
    finally:
        node.destroy_node()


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
