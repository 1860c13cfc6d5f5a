"""The plant's step sequence from plain data: a scripted transport answers (or stays silent), and the engine's
fallbacks, events and exit codes follow the rules of the loop."""
import math

import numpy as np
import pytest

from quartercar_plant import engine as engine_module
from quartercar_plant.engine import EXIT_DIVERGED, EXIT_ROAD_LOST, PlantEngine, RoadSilentError
from quartercar_plant.model import QuarterCar, QuarterCarParameters
from quartercar_plant.stepping import LoopSettings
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


def test_a_silent_controller_is_lost_once_and_the_plant_applies_zero():
    engine = engine_with(controllers={"ctrl": lambda k, x1: 800.0}, silent={50})
    engine.run(100)
    lost = [fields for name, fields in engine.transport.events if name == "controller_lost"]
    assert len(lost) == 1 and lost[0]["step"] == 50 and lost[0]["controller"] == "ctrl"
    efforts = [effort for _, _, effort in engine.transport.states]
    assert efforts[50] == 800.0 and set(efforts[51:]) == {0.0}  # lost for good: later answers are not used
    assert engine.summary()["controller_timeouts"] == 1 and engine.exit_code == 0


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
    assert engine.summary()["controller_timeouts"] == 0 and engine.summary()["steps"] == 100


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
