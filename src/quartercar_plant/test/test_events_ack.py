"""The plant's last wait: until its last event is acknowledged, or until a signal that came during it.

Fast DDS acknowledges at the writer's next heartbeat, seconds later; simulate signals the plant
once it and the recorder have the event. A signal from before the wait (Ctrl-C, which also ended
the run) must not cut it short, or the readers could miss the run's last event.
"""
import pytest

pytest.importorskip("rclpy")

from quartercar_common.node_support import shutdown  # noqa: E402
from quartercar_plant import plant_node  # noqa: E402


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
    def __init__(self, writer):
        self.events_pub = writer

    wait = plant_node.PlantNode._wait_until_events_acked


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


def test_the_wait_is_bounded(monkeypatch):
    monkeypatch.setattr(plant_node, "EVENTS_ACK_LIMIT_S", 0.0)
    writer = EventsWriter([])
    Plant(writer).wait()
    assert writer.calls == 0
