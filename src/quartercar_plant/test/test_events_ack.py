"""The plant's last wait: until its last event and loop samples are acknowledged, or until a signal
that came during it.

Fast DDS acknowledges at the writer's next heartbeat, seconds later; simulate signals the plant
once it and the recorder have the event. A signal from before the wait (Ctrl-C, which also ended
the run) must not cut it short, or the readers could miss the run's last event.
"""
import os
import select
import signal
import subprocess
import sys
import time
import types

import pytest

pytest.importorskip("rclpy")

from quartercar_common.node_support import shutdown
from quartercar_plant import plant_node


class EventsWriter:
    """wait_for_all_acked() answers from a script; a step can also deliver a signal."""

    def __init__(self, answers, signal_at=None):
        self.answers, self.signal_at, self.calls = list(answers), signal_at, 0

    def wait_for_all_acked(self, _timeout):
        self.calls += 1
        if self.calls == self.signal_at:
            shutdown.request(2)
        return self.answers.pop(0) if self.answers else False


class Plant:
    def __init__(self, *writers):
        self.writers = writers

    def wait(self, signals_at_end=None):
        at_end = shutdown.count if signals_at_end is None else signals_at_end
        plant_node.PlantNode._wait_until_acked(self, self.writers, at_end)


@pytest.fixture(autouse=True)
def clean_shutdown():
    saved = (shutdown.signal_number, shutdown.count)
    yield
    shutdown.signal_number, shutdown.count = saved


def test_returns_once_acknowledged():
    writer = EventsWriter([False, False, True, False])
    Plant(writer).wait()
    assert writer.calls == 3


def test_a_signal_during_the_wait_ends_it(monkeypatch):
    monkeypatch.setattr(plant_node, "EVENTS_ACK_LIMIT_S", 60.0)
    writer = EventsWriter([], signal_at=4)
    Plant(writer).wait()
    assert writer.calls == 4          # not 60 s of slices


def test_a_signal_from_before_the_wait_does_not_end_it():
    shutdown.request(2)               # the Ctrl-C that ended the run
    writer = EventsWriter([False, False, True])
    Plant(writer).wait()
    assert writer.calls == 3


def test_a_signal_after_the_run_ended_but_before_the_wait_ends_it(monkeypatch):
    monkeypatch.setattr(plant_node, "EVENTS_ACK_LIMIT_S", 60.0)
    at_end = shutdown.count
    shutdown.request(2)               # simulate's signal, while the plant still spun after its last event
    writer = EventsWriter([])
    Plant(writer).wait(signals_at_end=at_end)
    assert writer.calls == 0          # not 60 s of slices


def test_the_wait_is_bounded(monkeypatch):
    monkeypatch.setattr(plant_node, "EVENTS_ACK_LIMIT_S", 0.0)
    writer = EventsWriter([])
    Plant(writer).wait()
    assert writer.calls == 0


def test_waits_for_each_writer_in_turn():
    events, state = EventsWriter([True]), EventsWriter([False, False, True])
    Plant(events, state).wait()
    assert (events.calls, state.calls) == (1, 3)


def test_a_writer_that_is_never_acknowledged_waits_out_the_limit_only(monkeypatch):
    # A SIGKILLed reader never acknowledges: the wait ends at EVENTS_ACK_LIMIT_S, in slices. Each slice of a real
    # writer waits out its timeout: here on a clock that the writer advances, so the slices are counted exactly.
    clock = types.SimpleNamespace(now=0.0)
    monkeypatch.setattr(plant_node, "time", types.SimpleNamespace(monotonic=lambda: clock.now))
    monkeypatch.setattr(plant_node, "EVENTS_ACK_LIMIT_S", 1.0)
    monkeypatch.setattr(plant_node, "EVENTS_ACK_SLICE_S", 0.25)

    class SlowWriter(EventsWriter):
        def wait_for_all_acked(self, timeout):
            clock.now += timeout.nanoseconds / 1e9
            return super().wait_for_all_acked(timeout)
    events, state = SlowWriter([True]), SlowWriter([])
    Plant(events, state).wait()
    assert (events.calls, state.calls) == (1, 3)    # 0.25 s for the events, then 3 slices to the 1 s limit
    assert clock.now == 1.0


# ---------------------------------------------------------------------------
# A real writer and reader: the events are latched (contract.latched_qos), the reader another process.
READER = """
import sys, rclpy
from std_msgs.msg import String
from quartercar_common import contract
rclpy.init()
node = rclpy.create_node("events_ack_reader")
subscription = node.create_subscription(String, sys.argv[1], lambda m: print(m.data, flush=True),
                                        contract.latched_qos())
while subscription.get_publisher_count() < 1:
    rclpy.spin_once(node, timeout_sec=0.01)
print("matched", flush=True)
rclpy.spin(node)
"""


class Acks:
    """A real publisher whose wait_for_all_acked answers are kept."""

    def __init__(self, publisher):
        self.publisher, self.answers = publisher, []

    def wait_for_all_acked(self, timeout):
        self.answers.append(self.publisher.wait_for_all_acked(timeout))
        return self.answers[-1]


def read_line(process, timeout_s: float) -> str:
    ready, _, _ = select.select([process.stdout], [], [], timeout_s)
    return process.stdout.readline().strip() if ready else f"<nothing within {timeout_s} s>"


def stopped(pid: int) -> bool:
    with open(f"/proc/{pid}/stat") as stream:
        return stream.read().rsplit(")", 1)[1].split()[0] == "T"


def test_the_wait_ends_when_a_real_reader_acknowledges_and_not_while_it_cannot(module_domain, monkeypatch):
    import rclpy
    from std_msgs.msg import String

    from quartercar_common import contract

    topic = "/events_ack_test/events"
    context = rclpy.Context()
    rclpy.init(args=[], context=context, domain_id=module_domain)
    node = rclpy.create_node("events_ack_writer", context=context)
    publisher = node.create_publisher(String, topic, contract.latched_qos())
    reader = subprocess.Popen([sys.executable, "-c", READER, topic], stdout=subprocess.PIPE, text=True,
                              env={**os.environ, "ROS_DOMAIN_ID": str(module_domain)})
    try:
        assert read_line(reader, 30) == "matched"              # the reader has our writer ...
        deadline = time.monotonic() + 10
        while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert publisher.get_subscription_count() == 1         # ... and our writer the reader

        monkeypatch.setattr(plant_node, "EVENTS_ACK_LIMIT_S", 10.0)
        publisher.publish(String(data="finished"))
        acks = Acks(publisher)
        Plant(acks).wait()
        assert acks.answers[-1] is True                         # ended by the acknowledgement, not the limit
        assert read_line(reader, 5) == "finished"

        # A reader that cannot answer (stopped, as one starved or killed) never acknowledges: the wait is its limit.
        reader.send_signal(signal.SIGSTOP)
        deadline = time.monotonic() + 5
        while not stopped(reader.pid) and time.monotonic() < deadline:
            time.sleep(0.005)
        assert stopped(reader.pid)
        monkeypatch.setattr(plant_node, "EVENTS_ACK_LIMIT_S", 0.3)
        publisher.publish(String(data="finished again"))
        unacked = Acks(publisher)
        Plant(unacked).wait()
        assert len(unacked.answers) >= 2 and not any(unacked.answers)   # slices to the limit, none acknowledged

        reader.send_signal(signal.SIGCONT)                      # back: it takes the sample and acknowledges it
        monkeypatch.setattr(plant_node, "EVENTS_ACK_LIMIT_S", 10.0)
        resumed = Acks(publisher)
        Plant(resumed).wait()
        assert resumed.answers[-1] is True
        assert read_line(reader, 5) == "finished again"
    finally:
        reader.send_signal(signal.SIGCONT)
        reader.kill()
        reader.communicate(timeout=10)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
