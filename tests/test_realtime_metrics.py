"""Every metric of a realtime recording is measured from the run's start, as a lockstep one's.

A realtime plant stamps step k with wall-clock time (its step 0's time plus k dt); a lockstep one with sim time
k dt. The offline engine's recording, its stamps moved to the epoch as a realtime plant's are, is the same run
in realtime: every figure, and the run's time axis, must come out as they do for the lockstep file.
"""
import json
import struct

import numpy as np
import pytest
from mcap.reader import make_reader

import quartercar
from quartercar_analysis.recording_metrics import load_run, metrics_of
from quartercar_common import contract
from quartercar_recording.writer import Ros2McapWriter
from quartercar_scenario.offline_recording import record_scenario_offline
from quartercar_scenario.scenario import Scenario

EPOCH_NS = 1_798_170_848_123_456_789  # a wall-clock start that is not on the step grid
STAMPED = {contract.PLANT_JOINT_STATES, contract.PLANT_IMU, contract.PLANT_ROAD, contract.PLANT_TRUE_JOINT_STATES,
           contract.ACTUATOR_FORCE_STAMPED, contract.ROAD_SAMPLE}
STEP = ("rise_time_s", "settling_time_s", "overshoot_pct", "steady_state_error_m")
PLANT_TOPICS = (contract.PLANT_JOINT_STATES, contract.PLANT_IMU, contract.PLANT_ROAD)


def _restamped(data: bytes, shift_ns: int) -> bytes:
    """A CDR message with header.stamp (after the 4-byte encapsulation header) moved by shift_ns."""
    sec, nanosec = struct.unpack_from("<iI", data, 4)
    total = sec * 1_000_000_000 + nanosec + shift_ns
    return data[:4] + struct.pack("<iI", *divmod(total, 1_000_000_000)) + data[12:]


def _as_realtime(text: str) -> str:
    return text.replace('"lockstep"', '"realtime"')


def realtime_copy(source: str, output: str, skip_steps: int = 0) -> None:
    """`source`'s run as a realtime recorder writes it: stamps and times on the wall clock from EPOCH_NS, mode
    realtime, no /clock; the 'started' event published just before step 0. skip_steps: a recorder that joined
    late and missed the plant's first steps."""
    with open(source, "rb") as f, Ros2McapWriter(output) as writer:
        reader = make_reader(f)
        for record in reader.iter_metadata():
            writer.add_metadata(record.name, {k: _as_realtime(v) for k, v in record.metadata.items()})
        channels, seen = {}, {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            topic, data = channel.topic, message.data
            if topic == contract.CLOCK:
                continue
            if topic not in channels:
                channels[topic] = writer.add_topic(topic, schema.name, channel.metadata.get("offered_qos_profiles", ""))
            time_ns = EPOCH_NS + message.log_time
            if topic == contract.PLANT_EVENTS:
                text = struct.unpack_from("<I", data, 4)[0]
                event = json.loads(data[8:8 + text - 1].decode())
                event["mode"] = "realtime" if "mode" in event else None
                body = json.dumps({k: v for k, v in event.items() if v is not None}).encode() + b"\0"
                data = data[:4] + struct.pack("<I", len(body)) + body
                if event["event"] == "started":
                    time_ns = EPOCH_NS - 5_000  # published just before the plant takes its step 0's time
            elif topic in STAMPED:
                data = _restamped(data, EPOCH_NS)
                seen[topic] = seen.get(topic, 0) + 1
                if topic in PLANT_TOPICS and seen[topic] <= skip_steps:
                    continue
            writer.write(channels[topic], time_ns, time_ns, data)


@pytest.fixture(scope="module", params=[("step", "pid", 4.0), ("ramp-step-ramp", "passive", 6.0)], ids=str)
def runs(request, tmp_path_factory):
    """(lockstep file, the same run as a realtime file): runs whose every step figure is defined."""
    profile, controller, duration = request.param
    folder = tmp_path_factory.mktemp(profile)
    lockstep, realtime = str(folder / "lockstep.mcap"), str(folder / "realtime.mcap")
    record_scenario_offline(Scenario(profile=profile, controller=controller, duration=duration), lockstep)
    realtime_copy(lockstep, realtime)
    return lockstep, realtime


def test_a_realtime_recording_has_the_lockstep_metrics(runs):
    lockstep, realtime = (metrics_of(load_run(path)) for path in runs)
    assert all(lockstep[k] is not None for k in STEP)
    lockstep["recorded_fraction"].pop(contract.CLOCK, None)  # a lockstep run's own topic, not in the copy
    assert realtime == lockstep


def test_run_t_starts_at_the_run_start(runs):
    lockstep, realtime = (quartercar.load(path) for path in runs)
    np.testing.assert_array_equal(realtime.t, lockstep.t)
    assert realtime.t[0] == 0.0 and realtime.t[1000] == pytest.approx(1.0, abs=1e-12)


def test_a_recorder_that_missed_the_first_steps_keeps_the_run_time(runs, tmp_path):
    """200 steps unrecorded: the first recorded state is at 0.2 s, and the road's step still at 0.5 s."""
    late = str(tmp_path / "late.mcap")
    realtime_copy(runs[0], late, skip_steps=200)
    data = load_run(late)
    assert data.trajectory.time_s[0] == pytest.approx(0.2, abs=1e-12)
    whole = metrics_of(load_run(runs[0]))
    assert {k: metrics_of(data)[k] for k in STEP} == {k: whole[k] for k in STEP}


def stale_forces(path: str) -> int:
    """Steps of a realtime run whose applied force was not the controller's answer to the step before: the run's
    own timing error (a lockstep run has none; a realtime plant takes the newest answer at each deadline)."""
    from quartercar_recording.reader import read_recording
    rec = read_recording(path, topics=(contract.PLANT_JOINT_STATES, contract.ACTUATOR_FORCE_STAMPED))
    states, answers = rec.topics[contract.PLANT_JOINT_STATES], rec.topics[contract.ACTUATOR_FORCE_STAMPED]
    origin, dt = states["stamp_s"][0], 1e-3
    answer = dict(zip(np.rint((answers["stamp_s"] - origin) / dt).astype(int), answers["effort"][:, 0]))
    steps = np.rint((states["stamp_s"] - origin) / dt).astype(int)
    applied = states["effort"][1:, 0]  # the effort at step k is the force applied over the step before
    return int(sum(answer.get(k - 1) != force for k, force in zip(steps[1:], applied)))


def test_a_realtime_step_run_and_its_metrics_agree_with_lockstep(inprocess_runner, tmp_path):
    """A real realtime run (composed, so that the load of other processes moves it less): its figures, and
    `quartercar metrics` of its file, are the lockstep run's within the done-when tolerances (20 ms, 1 pp)
    widened by the steps this run applied a stale force in (each a step's worth of settling, and its share of
    the run in overshoot points)."""
    import subprocess
    scenario = Scenario(profile="step", controller="pid", duration=4.0, mode="realtime")
    realtime = inprocess_runner.run(scenario, str(tmp_path / "realtime.mcap")).output
    lockstep = str(tmp_path / "lockstep.mcap")
    record_scenario_offline(Scenario(profile="step", controller="pid", duration=4.0), lockstep)
    reference = metrics_of(load_run(lockstep))
    cli = subprocess.run(["quartercar", "metrics", "--json", realtime], capture_output=True, text=True, check=True)
    stale = stale_forces(realtime)
    for metrics in (metrics_of(load_run(realtime)), json.loads(cli.stdout)):
        why = f"{stale} stale forces, {metrics['late_steps']} late steps of {metrics['steps']}"
        assert metrics["steps"] == 4000, why
        assert metrics["settling_time_s"] == pytest.approx(reference["settling_time_s"], abs=0.020 + stale * 1e-3), why
        assert metrics["overshoot_pct"] == pytest.approx(reference["overshoot_pct"], abs=1.0 + 100 * stale / 4000), why
        assert metrics["rise_time_s"] == pytest.approx(reference["rise_time_s"], abs=0.020 + stale * 1e-3), why
