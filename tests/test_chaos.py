"""Chaos: stop one node of a lockstep run (SIGSTOP) for 0.5-6.5 s at a random moment, then continue it.

Lockstep waits for every answer and the plant for its recorder (max_unrecorded_steps), so the recording must be
the undisturbed run's, message for message and bit for bit, and no process may be left behind.
CI runs one seed per node; `make bench` more (QUARTERCAR_CHAOS_SEEDS=N) and the two 6.5 s recorder stops below
(30 s of the suite's time). They pass because the recorder receives over UDP: over shared memory a recorder stopped
that long can stay deaf (docs/topics-and-timing.md, "Transport limits").
"""
import json
import os
import random
import signal
import time

import numpy as np
import pytest

from quartercar_common import contract
from quartercar_recording.reader import read_recording
from quartercar_scenario.scenario import Scenario

NODES = ("road", "pid_controller", "recorder", "plant")
SEEDS = range(int(os.environ.get("QUARTERCAR_CHAOS_SEEDS", "1")))
BENCH_ONLY = pytest.mark.skipif("QUARTERCAR_CHAOS_SEEDS" not in os.environ,
                                reason="make bench: the long recorder stops (QUARTERCAR_CHAOS_SEEDS=N)")
SCENARIO = dict(profile="sine", controller="pid", duration=2.0)
STOP_S = (0.5, 6.5)
# When a message was sent (wall clock) and when the recorder took it (its newest /clock then): the timing, which a
# pause changes; the messages themselves must not change.
WALL_COLUMNS = ("publish_time_ns", "log_time_ns")


def loop_messages(path: str) -> dict:
    """Every loop topic's columns (the events carry wall times, so they are compared by name only; the
    controller's compute times are wall times)."""
    rec = read_recording(path)
    out = {topic: {c: v for c, v in columns.items() if c not in WALL_COLUMNS}
           for topic, columns in rec.topics.items() if topic not in (contract.PLANT_EVENTS,
                                                                     contract.ACTUATOR_COMPUTE_TIME)}
    out["events"] = [json.loads(e)["event"] for e in rec.topics[contract.PLANT_EVENTS]["data"]]
    return out


def differences(a: dict, b: dict) -> list[str]:
    out = [f"{t}: only in one" for t in set(a) ^ set(b)]
    for topic in set(a) & set(b):
        if topic == "events":
            out += [] if a[topic] == b[topic] else [f"events {a[topic]} != {b[topic]}"]
            continue
        for column, values in a[topic].items():
            other = b[topic].get(column)
            same = (np.array_equal(values, other) if isinstance(values, np.ndarray) else list(values) == list(other))
            if not same:
                out.append(f"{topic}.{column}: {len(values)} vs {len(other)} values, not equal")
    return out


@pytest.fixture(scope="module")
def reference(runner, tmp_path_factory):
    path = str(tmp_path_factory.mktemp("chaos") / "undisturbed.mcap")
    assert runner.run(Scenario(**SCENARIO), path).status == "finished"
    return loop_messages(path)


def stop_while_stepping(runner, monkeypatch, name: str, after_s: float, stop_s: float) -> dict:
    """SIGSTOP node `name` after_s after the plant started stepping, for stop_s, then SIGCONT."""
    from quartercar_scenario.runner import ProcessRun

    original, done = ProcessRun.wait, {}

    def wait_and_stop(run, predicate, timeout, what, processes):
        if what == "the plant to finish" and not done:
            original(run, lambda: run.events.started() or predicate(), timeout, "the plant to start", processes)
            done.update(after_s=after_s, stop_s=stop_s)
            time.sleep(done["after_s"])
            victim = next(p for p in runner.current if p.spec.name == name).process
            victim.send_signal(signal.SIGSTOP)
            time.sleep(done["stop_s"])
            victim.send_signal(signal.SIGCONT)
        return original(run, predicate, timeout, what, processes)

    monkeypatch.setattr(ProcessRun, "wait", wait_and_stop)
    return done


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("name", NODES)
def test_a_stopped_node_changes_nothing_in_the_recording(runner, reference, tmp_path, monkeypatch, name, seed):
    rng = random.Random(f"{name}-{seed}")
    stop = stop_while_stepping(runner, monkeypatch, name, rng.uniform(0.0, 1.0), rng.uniform(*STOP_S))
    result = runner.run(Scenario(**SCENARIO), str(tmp_path / f"{name}.mcap"))
    assert stop, "the node was never stopped"
    assert result.status == "finished", result.message
    assert result.plant_summary["controller_timeouts"] == 0
    assert differences(loop_messages(result.output), reference) == [], stop
    assert all(p.process.poll() is not None for p in runner.current)   # no process left behind


@BENCH_ONLY
def test_a_recorder_stopped_for_6_5_s_pauses_the_run_and_records_every_step(runner, tmp_path, monkeypatch):
    """12 s of sim time is ~7 s of stepping: stopped after 1 s, the recorder would miss more than the topics'
    depth (5,000) if the plant ran on."""
    stop_while_stepping(runner, monkeypatch, "recorder", 1.0, 6.5)
    result = runner.run(Scenario(profile="sine", controller="pid", duration=12.0), str(tmp_path / "stopped.mcap"))
    assert result.status == "finished"
    counts = read_recording(result.output).message_counts
    for topic in (contract.CLOCK, contract.PLANT_JOINT_STATES, contract.PLANT_IMU, contract.PLANT_ROAD,
                  contract.ACTUATOR_FORCE, contract.ACTUATOR_FORCE_STAMPED):
        assert counts[topic] == 12_000, topic
    assert counts[contract.ROAD_SAMPLE] == counts[contract.ROAD_DISPLACEMENT] == 12_001   # t_0 and t_1 first
    with open(os.path.join(os.path.splitext(result.output)[0] + ".logs", "plant.log")) as log:
        assert "waiting for the recorder" in log.read()     # the plant did wait, its history did not save it
    from quartercar_analysis.recording_metrics import recording_metrics
    fractions = recording_metrics(result.output)["recorded_fraction"]
    assert {t: f for t, f in fractions.items() if f is not None and f != 1.0} == {}


@BENCH_ONLY
def test_in_realtime_a_recorder_stopped_for_6_5_s_records_again_and_the_loss_is_counted(tmp_path, monkeypatch):
    """Realtime keeps its clock, so what the writers' histories could not hold is lost, and counted per topic."""
    from quartercar_analysis.recording_metrics import recording_metrics
    from quartercar_scenario.runner import Runner

    runner = Runner(log=lambda *_: None, rt_priority=0)
    try:
        stop_while_stepping(runner, monkeypatch, "recorder", 1.0, 6.5)
        result = runner.run(Scenario(profile="sine", controller="pid", duration=10.0, mode="realtime"),
                            str(tmp_path / "rt.mcap"))
    finally:
        runner.close()
    assert result.status == "finished"
    states = read_recording(result.output, topics=(contract.PLANT_JOINT_STATES,)).topics[contract.PLANT_JOINT_STATES]
    stamps = states["stamp_s"] - states["stamp_s"][0]
    assert stamps[-1] > 9.9                                # recorded to the end, after the stop
    fraction = recording_metrics(result.output)["recorded_fraction"][contract.PLANT_JOINT_STATES]
    assert fraction == pytest.approx(stamps.size / 10_000)  # what is missing is counted, not hidden
