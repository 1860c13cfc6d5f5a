"""The plant's step sequence from plain data: a scripted transport answers (or stays silent), and the engine's
fallbacks, events and exit codes follow the rules of the loop."""
import math

import numpy as np
import pytest

from quartercar_plant import engine as engine_module
from quartercar_plant.engine import EXIT_DIVERGED, EXIT_ROAD_LOST, PlantEngine, RoadSilentError
from quartercar_plant.model import QuarterCar, QuarterCarParameters
from quartercar_plant.stepping import AnswerBuffer, LoopSettings
from quartercar_plant.vehicles import QuarterCarPlant

DT_NS = 1_000_000


class Script:
    """A lockstep transport without ROS: the road answers every clock with `road(t)`, each controller of
    `controllers` (node name -> force(k, x1)) answers state k unless k is in `silent`; waits never block."""

    logger = None

    def __init__(self, engine, controllers, road=lambda t: 0.0, silent=(), road_silent_from=math.inf):
        self.engine, self.controllers, self.road = engine, controllers, road
        self.silent, self.road_silent_from = set(silent), road_silent_from
        self.events, self.states, self.clocks = [], [], []

    def stop_requested(self):
        return False

    def publish_step(self, time_ns, messages):
        k = time_ns // DT_NS
        self.states.append((k, messages.position[0], messages.effort()[0]))
        channel = self.engine.channels[0]
        for node, force in self.controllers.items():
            if k not in self.silent and channel.selector.accepts(node):  # as the node's force callback
                channel.forces.put(time_ns, force(k, messages.position[0]))

    def publish_clock(self, time_ns):
        self.clocks.append(time_ns)
        buffer = self.engine.roads[0]
        for t_ns in ([time_ns] if time_ns == 0 else []) + [time_ns + DT_NS]:
            if t_ns // DT_NS < self.road_silent_from:
                buffer.put(t_ns, self.road(t_ns * 1e-9))

    def wait(self, answered, timeout):
        return answered()

    def between_steps(self):
        pass

    def silence_reason(self):
        return ""

    def event(self, name, **fields):
        self.events.append((name, fields))


def engine_with(loop=None, **script):
    loop = loop or LoopSettings(answer_timeout=0.01)
    engine = PlantEngine(QuarterCarPlant(QuarterCarParameters(), loop.time_step), loop, None)
    engine.transport = Script(engine, **script)
    return engine


def test_the_steps_integrate_what_the_controller_answered():
    """F_k = 500 N for every state: the body follows QuarterCar stepped by hand with the same forces."""
    engine = engine_with(controllers={"ctrl": lambda k, x1: 500.0}, road=lambda t: 0.01)
    summary = engine.run(200)
    reference = QuarterCar(QuarterCarParameters(), 1e-3)
    reference.reset(0.01)
    body = []
    for _ in range(200):
        body.append(reference.physical_state[0])
        reference.step(500.0, 0.01)
    np.testing.assert_array_equal([x1 for _, x1, _ in engine.transport.states], body)
    assert summary["steps"] == 200 and engine.exit_code == 0
    assert [name for name, _ in engine.transport.events] == ["started", "finished"]
    # The effort published with x_k is the command accepted for the step that ended: 0 N first, then 500 N.
    assert [effort for _, _, effort in engine.transport.states[:3]] == [0.0, 500.0, 500.0]
    # The clock of step k + 1 goes out before step k is integrated; none after the last step.
    assert engine.transport.clocks == [k * DT_NS for k in range(200)]


def test_a_silent_controller_falls_back_and_is_taken_back_once_it_answers_again():
    """Silent at state 50 only: 0 N for the steps the plant could not match to an answer, then its own again."""
    engine = engine_with(controllers={"ctrl": lambda k, x1: 800.0}, silent={50})
    summary = engine.run(100)
    lost = [fields for name, fields in engine.transport.events if name == "controller_lost"]
    assert len(lost) == 1 and lost[0]["step"] == 50 and lost[0]["controller"] == "ctrl"
    efforts = [effort for _, _, effort in engine.transport.states]
    # Its answer to state 51 names a state after the loss: back at the boundary before step 52. The effort
    # published with x_k is the command of step k - 1.
    assert efforts[50] == 800.0 and efforts[51:53] == [0.0, 0.0] and set(efforts[53:]) == {800.0}
    spans = [fields for name, fields in engine.transport.events if name == "fallback"]
    assert [(s["start_step"], s["step"], s["controller"]) for s in spans] == [(50, 52, "ctrl")]
    assert spans[0]["duration_s"] == pytest.approx(0.002) and spans[0]["ended"].startswith("taken back")
    assert summary["fallback_spans"] == 1 and summary["fallback_time_s"] == pytest.approx(0.002)
    assert summary["controller_timeouts"] == 1 and engine.exit_code == 0
    assert summary["degraded"] == ("controller ctrl fell back to 0 N for 0.002 s of 0.100 s (2.0 % > "
                                   "max_fallback_pct=1 %), 1 span from t=0.050 s")


def test_a_controller_whose_process_exited_is_lost_at_once_without_a_timeout():
    """An orchestrator says the controller exited while the plant waits for its answer to state 50."""
    engine = engine_with(controllers={"ctrl": lambda k, x1: 800.0}, silent=set(range(50, 100)))
    publish = engine.transport.publish_step

    def publish_and_exit(time_ns, messages):
        publish(time_ns, messages)
        if time_ns == 50 * DT_NS:
            engine.controller_exited("/ctrl", "ctrl exited with code -9")
            engine.controller_exited("other", "other exited with code 0")   # not driving: no effect
    engine.transport.publish_step = publish_and_exit
    engine.run(100)
    lost = [fields for name, fields in engine.transport.events if name == "controller_lost"]
    assert [(e["step"], e["controller"]) for e in lost] == [(50, "ctrl")]
    assert "ctrl exited with code -9" in lost[0]["message"]
    summary = engine.summary()
    assert summary["controller_timeouts"] == 0 and summary["steps"] == 100
    # One span, open until the run ended: steps 50..99 at 0 N.
    spans = [fields for name, fields in engine.transport.events if name == "fallback"]
    assert [(s["start_step"], s["step"], s["ended"]) for s in spans] == [(50, 100, "the run ended")]
    assert summary["fallback_spans"] == 1 and summary["fallback_time_s"] == pytest.approx(0.05)
    assert summary["degraded"].startswith("controller ctrl fell back to 0 N for 0.050 s of 0.100 s (50.0 %")


def test_a_silent_road_ends_the_run_with_its_exit_code():
    engine = engine_with(controllers={"ctrl": lambda k, x1: 0.0}, road_silent_from=31)
    summary = engine.run(100)
    assert engine.exit_code == EXIT_ROAD_LOST and summary["steps"] == 30
    road_lost = [fields for name, fields in engine.transport.events if name == "road_lost"]
    assert road_lost[0]["step"] == 30 and "answer_timeout=0.01 s" in road_lost[0]["message"]


def test_a_road_that_never_answers_the_first_clock_is_a_start_up_error(monkeypatch):
    monkeypatch.setattr(engine_module, "FIRST_ANSWER_LIMIT_S", 0.05)
    monkeypatch.setattr(engine_module, "FIRST_CLOCK_REPEAT_S", 0.01)
    engine = engine_with(controllers={"ctrl": lambda k, x1: 0.0}, road_silent_from=0)
    with pytest.raises(RoadSilentError, match="did not answer the first /clock within 0.05 s"):
        engine.run(10)
    assert engine.first_clock_repeats >= 1 and set(engine.transport.clocks) == {0}  # repeated, never past it


def test_unstable_feedback_stops_with_the_diverged_event():
    """Positive feedback of 1e6 N/m on x1 after a road step: the state leaves divergence_limit."""
    engine = engine_with(controllers={"ctrl": lambda k, x1: 1e6 * x1}, road=lambda t: 0.05 if t > 0 else 0.0)
    summary = engine.run(5000)
    assert engine.exit_code == EXIT_DIVERGED and summary["steps"] < 5000
    diverged = [fields for name, fields in engine.transport.events if name == "diverged"]
    assert "beyond divergence_limit=0.5 m" in diverged[0]["message"]


def test_a_scheduled_switch_happens_at_its_step_boundary():
    """Controllers a (100 N) and b (200 N) both answer; the plant applies a's until 0.04 s, then b's."""
    loop = LoopSettings(answer_timeout=0.01, active_controller="a", switch_schedule="0.04:b")
    engine = engine_with(loop, controllers={"a": lambda k, x1: 100.0, "b": lambda k, x1: 200.0})
    engine.run(80)
    switched = [fields for name, fields in engine.transport.events if name == "switched"]
    assert [(s["step"], s["previous"], s["active"]) for s in switched] == [(40, "a", "b")]
    efforts = [effort for _, _, effort in engine.transport.states]
    assert set(efforts[1:41]) == {100.0} and set(efforts[41:]) == {200.0}


class Clock:
    """Wall time for a realtime run without waiting: wait_until() moves it to the deadline."""

    def __init__(self):
        self.t = 100.0

    def monotonic(self):
        return self.t

    perf_counter = monotonic


class RealtimeScript:
    """A realtime transport on a Clock: at each deadline, before step k, the controller answers the states
    queued for it, at most `catch_up` of them, unless `stopped(k)` (a SIGSTOPped node); the road answers the
    state of step k as it is published unless `road_stopped(k)`."""

    logger = None

    def __init__(self, engine, clock, force=300.0, stopped=lambda k: False, road_stopped=lambda k: False,
                 catch_up=5):
        self.engine, self.clock, self.force, self.catch_up = engine, clock, force, catch_up
        self.stopped, self.road_stopped = stopped, road_stopped
        self.queue, self.answered, self.events, self.efforts = [], [], [], []
        self.t0 = clock.t

    def step(self) -> int:
        return round((self.clock.t - self.t0) / 1e-3)

    def stop_requested(self):
        return False

    def now_ns(self):
        return 0

    def publish_step(self, time_ns, messages):
        self.queue.append(time_ns)
        self.efforts.append(messages.effort()[0])
        if not self.road_stopped(self.step()):
            self.engine.roads[0].put(time_ns, 0.0)

    def wait_until(self, deadline):
        self.clock.t = max(self.clock.t, deadline)
        k = self.step()
        if self.stopped(k):
            return
        channel = self.engine.channels[0]
        for stamp in self.queue[:self.catch_up]:
            if channel.selector.accepts("ctrl"):
                channel.forces.put(stamp, self.force)
            self.answered.append((k, stamp))
        del self.queue[:self.catch_up]

    def event(self, name, **fields):
        self.events.append((name, fields))


def realtime_engine(monkeypatch, **script):
    """20.5 ms, not 20: step times are sums of floats, and a silence of exactly 20 ms would be a tie."""
    clock = Clock()
    monkeypatch.setattr(engine_module, "time", clock)
    monkeypatch.setattr(AnswerBuffer, "_clock", staticmethod(clock.monotonic))
    loop = LoopSettings(mode="realtime", watchdog_timeout=0.0205)
    engine = PlantEngine(QuarterCarPlant(QuarterCarParameters(), loop.time_step), loop, None)
    engine.transport = RealtimeScript(engine, clock, **script)
    return engine


def events_named(engine, name):
    return [fields for event, fields in engine.transport.events if event == name]


def test_realtime_a_controller_stopped_for_half_a_second_is_taken_back_once_it_has_caught_up(monkeypatch):
    """Stopped before steps 500..999: its last answer came at step 499, so it is lost at step 520 (21 ms). From
    step 1000 on it answers the 501 states queued meanwhile, 5 a step while one more comes each step: before step
    1000 + j its newest answer names state 503 + 5 j, current (>= 1000 + j - 20.5) from j = 120 on."""
    engine = realtime_engine(monkeypatch, stopped=lambda k: 500 <= k < 1000)
    summary = engine.run(2000)
    script = engine.transport
    lost, spans = events_named(engine, "controller_lost"), events_named(engine, "fallback")
    assert [e["step"] for e in lost] == [520] and "watchdog_timeout=0.0205 s" in lost[0]["message"]
    assert next(k for k, _ in script.answered if k > 499) == 1000   # it answered at once after the stop ...
    assert [(s["start_step"], s["step"]) for s in spans] == [(520, 1120)]   # ... and drives once it is current
    assert spans[0]["duration_s"] == pytest.approx(0.6) and spans[0]["ended"].startswith("taken back")
    efforts = script.efforts                             # published with x_k: the command of step k
    assert set(efforts[1:520]) == {300.0} and set(efforts[520:1120]) == {0.0} and set(efforts[1120:]) == {300.0}
    assert summary["fallback_spans"] == 1 and summary["controller_timeouts"] == 1
    assert summary["fallback_time_s"] == pytest.approx(0.6)
    assert summary["degraded"] == ("controller ctrl fell back to 0 N for 0.600 s of 2.000 s (30.0 % > "
                                   "max_fallback_pct=1 %), 1 span from t=0.520 s")


def test_realtime_a_controller_late_once_is_taken_back_at_its_next_answer(monkeypatch):
    """Silent before steps 300..324 (a watchdog miss at step 320), then answering every state: back at 325."""
    engine = realtime_engine(monkeypatch, stopped=lambda k: 300 <= k < 325, catch_up=100)
    summary = engine.run(1000)
    spans = events_named(engine, "fallback")
    assert [(s["start_step"], s["step"]) for s in spans] == [(320, 325)]
    assert summary["fallback_time_s"] == pytest.approx(0.005) and summary["degraded"] == ""  # 0.5 % of the run


def test_realtime_a_frozen_road_is_counted_and_degrades_the_run(monkeypatch):
    """No road sample for the states of steps 200..599: its last at step 199, stale at 220 (21 ms), back at 601
    (the sample of state 600 is in before step 601)."""
    engine = realtime_engine(monkeypatch, road_stopped=lambda k: 200 <= k < 600)
    summary = engine.run(1000)
    stale, back = events_named(engine, "road_stale"), events_named(engine, "road_back")
    assert [e["step"] for e in stale] == [220] and [e["step"] for e in back] == [601]
    assert summary["road_stale_spans"] == 1 and summary["road_stale_time_s"] == pytest.approx(0.381)
    assert summary["fallback_spans"] == 0
    assert summary["degraded"] == ("the road was frozen at its last height for 0.381 s of 1.000 s (38.1 % > "
                                   "max_road_stale_pct=1 %), 1 span from t=0.220 s")
