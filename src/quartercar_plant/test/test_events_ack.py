"""The plant's last wait: until its last event and loop samples are acknowledged, or until a signal
that came during it.

Fast DDS acknowledges at the writer's next heartbeat, seconds later; simulate signals the plant
once it and the recorder have the event. A signal from before the wait (Ctrl-C, which also ended
the run) must not cut it short, or the readers could miss the run's last event.
"""
import time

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
    # A SIGKILLed reader never acknowledges: the wait ends at EVENTS_ACK_LIMIT_S, in slices.
    monkeypatch.setattr(plant_node, "EVENTS_ACK_LIMIT_S", 0.2)
    monkeypatch.setattr(plant_node, "EVENTS_ACK_SLICE_S", 0.05)
    events, state = EventsWriter([True]), EventsWriter([])
    started = time.monotonic()
    Plant(events, state).wait()
    assert events.calls == 1 and state.calls > 1
    assert 0.2 <= time.monotonic() - started < 2.0
