"""The quarter-car metrics use the plant parameters in force at each sample: the run's start values, then each
live change the recorder wrote, from the first sample the plant published after it."""
import json

import numpy as np
import pytest
from live_tuner import tuned_run

from quartercar_analysis.metrics import run_metrics
from quartercar_analysis.parameters_in_force import (
    PARAMETER_CHANGES,
    first_sample_in_force,
    parameter_timeline,
    per_sample,
)
from quartercar_analysis.recording_metrics import load_run, recording_metrics
from quartercar_common import cdr, contract
from quartercar_plant.model import STANDARD_GRAVITY, QuarterCarParameters, discretize
from quartercar_plant.vehicles import CORNERS
from quartercar_recording.reader import read_recording
from quartercar_recording.writer import Ros2McapWriter, qos_profiles_yaml
from quartercar_scenario.scenario import Scenario

DT_NS = 1_000_000
STEPS = 1000
WALL0_NS = 1_798_000_000_000_000_000  # the plant's first publish, on the wall clock
STATE_LAG_NS = 300_000  # in step k's wall-clock millisecond, the plant publishes x_k this late,
CLOCK_LAG_NS = 600_000  # and (lockstep) the clock of step k+1 this late, just before it integrates step k


def _wall_s(mode: str, step: int) -> float:
    """A wall-clock time at which a change holds from sample `step` on: lockstep, while the plant waits for the
    answers to x_step (after publishing it, before sending the next clock); realtime, before x_step is published."""
    lag_ns = (STATE_LAG_NS + CLOCK_LAG_NS) // 2 if mode == "lockstep" else STATE_LAG_NS // 2
    return (WALL0_NS + step * DT_NS + lag_ns) * 1e-9


def _deflection(k):
    """x3 - x2: a tire deflection that grows through the run (its peak is at the end)."""
    return 0.01 * np.sin(2 * np.pi * 7.0 * k * 1e-3) * (1.0 + 3.0 * k / STEPS)


def _write_run(path, changes, mode="lockstep", truth=False):
    """A quarter-car recording as the recorder writes it: sim-time stamps, wall-clock publish times, the plant's
    provenance (defaults) and `changes` (node, name, value, stamp_s) in PARAMETER_CHANGES; with `truth`, the same
    states on the true-state topic too (a plant with a sensor model)."""
    k = np.arange(STEPS)
    x3 = 0.02 * np.sin(2 * np.pi * 1.3 * k * 1e-3)
    x2 = x3 - _deflection(k)
    x1 = 0.5 * x2
    qos = qos_profiles_yaml("reliable", "volatile", "keep_last", 100)
    states, road, imu = cdr.JointStatePacker(["body", "wheel"], 2, 2, 2), cdr.JointStatePacker(["road"], 1, 1), \
        cdr.ImuPacker(contract.BODY_JOINT)
    plant = {**QuarterCarParameters().as_dict(), "mode": mode, "time_step": 1e-3, "model": "quarter"}
    with Ros2McapWriter(str(path)) as writer:
        writer.add_metadata("quartercar.parameters.plant", {name: json.dumps(v) for name, v in plant.items()})
        channels = {topic: writer.add_topic(topic, contract.TOPIC_TYPES[topic], qos)
                    for topic in (contract.PLANT_JOINT_STATES, contract.PLANT_ROAD, contract.PLANT_IMU,
                                  *((contract.PLANT_TRUE_JOINT_STATES,) if truth else ()))}
        events = writer.add_topic(contract.PLANT_EVENTS, "std_msgs/msg/String", qos)
        writer.write(events, 0, WALL0_NS - DT_NS, cdr.encode_string(json.dumps({"event": "started", "mode": mode,
                                                                                "time_step": 1e-3})))
        clock = writer.add_topic(contract.CLOCK, "rosgraph_msgs/msg/Clock", qos) if mode == "lockstep" else None
        if clock is not None:
            writer.write(clock, 0, WALL0_NS - DT_NS, cdr.pack_clock(0))
        for i in range(STEPS):
            stamp = i * DT_NS if mode == "lockstep" else WALL0_NS + i * DT_NS
            publish = WALL0_NS + i * DT_NS + STATE_LAG_NS
            if clock is not None:
                writer.write(clock, stamp + DT_NS, WALL0_NS + i * DT_NS + CLOCK_LAG_NS, cdr.pack_clock(stamp + DT_NS))
            writer.write(channels[contract.PLANT_JOINT_STATES], stamp, publish,
                         states.pack(stamp, (x1[i], x2[i]), (0.0, 0.0), (0.0, 0.0)))
            if truth:
                writer.write(channels[contract.PLANT_TRUE_JOINT_STATES], stamp, publish,
                             states.pack(stamp, (x1[i], x2[i]), (0.0, 0.0), (0.0, 0.0)))
            writer.write(channels[contract.PLANT_ROAD], stamp, publish, road.pack(stamp, (x3[i],), (0.0,)))
            writer.write(channels[contract.PLANT_IMU], stamp, publish,
                         imu.pack(stamp, (0.0, 0.0, 0.0), (0.0, 0.0, STANDARD_GRAVITY + 0.1 * x1[i])))
        if changes:
            channel = writer.add_topic(PARAMETER_CHANGES, "std_msgs/msg/String", qos)
            for node, name, value, stamp_s in changes:
                line = json.dumps({"event": "parameter_changed", "node": node, "name": name, "value": value,
                                   "stamp_s": stamp_s})
                writer.write(channel, 0, 0, cdr.encode_string(line))
    return x2, x3


def _tire_figures(kt, static, x2, x3):
    """The dynamic tire force figures, computed here from per-sample arrays."""
    force = kt * (x3 - x2)
    return {"max_dynamic_tire_force_n": np.max(np.abs(force)),
            "rms_dynamic_tire_force_n": np.sqrt(np.mean(force ** 2)),
            "peak_tire_unloading_n": max(0.0, -np.min(force)),
            "max_dynamic_tire_load_pct": 100.0 * np.max(np.abs(force / static)),
            "rms_dynamic_tire_load_pct": 100.0 * np.sqrt(np.mean((force / static) ** 2))}


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_a_live_change_of_tire_stiffness_and_mass_changes_the_tire_force_metrics_from_its_sample(tmp_path, mode):
    path = tmp_path / "changed.mcap"
    # lockstep: the mass changes between steps, after the clock of step 700 went out and step 699 was integrated
    mass_s = (WALL0_NS + 699 * DT_NS + CLOCK_LAG_NS + 200_000) * 1e-9 if mode == "lockstep" else _wall_s(mode, 700)
    x2, x3 = _write_run(path, [("/plant", "tire_stiffness", 90000.0, _wall_s(mode, 400)),
                               ("/pid_controller", "kp", 1.0, _wall_s(mode, 500)),  # not the plant's: no effect
                               ("/plant", "sprung_mass", 200.0, mass_s)], mode)
    start = QuarterCarParameters()
    k = np.arange(STEPS)
    kt = np.where(k < 400, start.tire_stiffness, 90000.0)
    static = np.where(k < 700, (300.0 + 50.0) * STANDARD_GRAVITY, (200.0 + 50.0) * STANDARD_GRAVITY)
    expected = _tire_figures(kt, static, x2, x3)
    before = _tire_figures(start.tire_stiffness, start.static_tire_load_n, x2, x3)
    got = recording_metrics(str(path))
    for name, value in expected.items():
        assert got[name] == pytest.approx(value, rel=1e-12), name
        assert abs(value - before[name]) > 0.1 * abs(before[name]), name  # the change matters to each figure
    assert load_run(str(path)).warnings == []


def test_the_body_acceleration_from_the_true_state_uses_the_sprung_mass_and_suspension_in_force(tmp_path):
    path = tmp_path / "truth.mcap"
    x2, _ = _write_run(path, [("/plant", "sprung_mass", 200.0, _wall_s("lockstep", 700)),
                              ("/plant", "suspension_stiffness", 24000.0, _wall_s("lockstep", 200))], truth=True)
    k = np.arange(STEPS)
    ks, mb = np.where(k < 200, 18000.0, 24000.0), np.where(k < 700, 300.0, 200.0)
    accel = -ks * (0.5 * x2 - x2) / mb  # x1 = x2 / 2, at rest, no force
    got = recording_metrics(str(path))
    assert got["rms_body_accel_mps2"] == pytest.approx(np.sqrt(np.mean(accel ** 2)), rel=1e-12)
    assert got["peak_body_accel_mps2"] == pytest.approx(np.max(np.abs(accel)), rel=1e-12)


def test_a_change_on_no_clock_of_the_samples_is_reported_and_not_guessed(tmp_path):
    path = tmp_path / "unplaced.mcap"
    x2, x3 = _write_run(path, [("/plant", "tire_stiffness", 90000.0, 5.0e8)])  # neither sim nor wall time here
    run = load_run(str(path))
    assert any("tire_stiffness changed to 90000.0" in w and "not on" in w for w in run.warnings)
    start = QuarterCarParameters()
    expected = _tire_figures(start.tire_stiffness, start.static_tire_load_n, x2, x3)
    got = recording_metrics(str(path))
    assert got["rms_dynamic_tire_force_n"] == pytest.approx(expected["rms_dynamic_tire_force_n"], rel=1e-12)


def test_the_timeline_places_changes_on_the_clocks_publish_times_then_the_states_then_their_stamps():
    stamps = np.arange(10) * 1e-3
    publish = 1.8e9 + np.arange(10) * 1e-3 + 3e-4
    clock, clock_publish = np.arange(11) * 1e-3, 1.8e9 + np.arange(-1, 10) * 1e-3 + 6e-4  # clock k+1 after x_k
    lockstep = (stamps, publish, clock, clock_publish)
    assert first_sample_in_force(1.8e9 + 4.4e-3, *lockstep) == 4     # waiting for x_4's answers: x_4's step on
    assert first_sample_in_force(1.8e9 + 4.7e-3, *lockstep) == 5     # after the clock of step 5: from step 5
    assert first_sample_in_force(1.8e9 - 1.0, *lockstep) == 0        # before the first step
    assert first_sample_in_force(1.8e9 + 1.0, *lockstep) == 10       # after the last clock: none
    assert first_sample_in_force(1.8e9 + 4.4e-3, stamps, publish) == 5  # realtime: published after the change
    assert first_sample_in_force(1.8e9 + 4.1e-3, stamps, publish) == 4
    assert first_sample_in_force(4e-3, stamps, publish) == 4            # a plant on sim time
    assert first_sample_in_force(4e-3, stamps, np.zeros(10)) == 4       # publish times unknown
    assert first_sample_in_force(1.8e9 + 4.1e-3, stamps, stamps, clock, clock) is None  # composed: all sim time
    start = QuarterCarParameters()
    segments = parameter_timeline(start, [(7, "sprung_mass", 200.0), (3, "tire_stiffness", 9e4),
                                          (3, "tire_stiffness", 8e4)])
    assert [first for first, _ in segments] == [0, 3, 7]
    assert per_sample(segments, 10, "tire_stiffness").tolist() == [1.8e5] * 3 + [8e4] * 7
    assert per_sample(segments, 10, "static_tire_load_n").tolist() == \
        [start.static_tire_load_n] * 7 + [250.0 * STANDARD_GRAVITY] * 3


def test_run_metrics_takes_per_sample_tire_stiffness_and_static_load():
    k = np.arange(STEPS)
    x3 = np.zeros(STEPS)
    x2 = -_deflection(k)
    kt = np.where(k < 300, 1.8e5, 1.2e5)
    static = np.full(STEPS, 3000.0)
    zeros = np.zeros(STEPS)
    got = run_metrics(k * 1e-3, zeros, x2, zeros, zeros, x3, QuarterCarParameters(), None, tire_stiffness=kt,
                      static_tire_load_n=static)
    for name, value in _tire_figures(kt, static, x2, x3).items():
        assert got[name] == pytest.approx(value, rel=1e-12), name


def _one_step_error(params, states, roads, k):
    """|x2 at k+1 as recorded - as the plant's exact discretization with `params` gives it from the state at k|."""
    (x1, x2), (v1, v2), x3 = states["position"][k], states["velocity"][k], roads["position"][:, 0]
    m = discretize(params, 1e-3)
    xi = np.array([x1, v1, x2, params.unsprung_mass * v2 - params.tire_damping * x3[k]])
    # effort[0] at k+1 is the force held over the step from k
    following = m.phi @ xi + m.gamma_force * states["effort"][k + 1, 0] + m.gamma_road0 * x3[k] \
        + m.gamma_road1 * x3[k + 1]
    return abs(following[2] - states["position"][k + 1, 1])


def test_a_lockstep_run_with_a_live_tire_stiffness_change_has_metrics_of_the_stiffness_in_force(runner, tmp_path):
    scenario = Scenario(profile="sine", controller="pid", duration=1.0, sets={"start_time": 0.1})
    output, seen_ns = tuned_run(runner, tmp_path, scenario, "plant", "tire_stiffness", 90000.0)
    rec = read_recording(output)
    change = rec.topics[PARAMETER_CHANGES]
    # The plant took the change at the sim time of the last clock it had sent: not before the one the tuner had
    # seen when it asked, not after the one the recorder had seen when the change came.
    states = rec.topics[contract.PLANT_JOINT_STATES]
    roads = rec.topics[contract.PLANT_ROAD]
    x2, x3 = states["position"][:, 1], roads["position"][:, 0]
    first = load_run(output).params_in_force[1][0]
    low, high = seen_ns // DT_NS, int(change["log_time_ns"][0]) // DT_NS
    assert low <= first <= high
    # The plant's own discrete model, from each recorded state, says which stiffness integrated each step: the
    # start's up to sample `first`, the new one from it (the tire force at `first` is the new stiffness's).
    new = QuarterCarParameters(tire_stiffness=90000.0)
    scale = np.max(np.abs(x2))
    for step, right, wrong in ((first - 1, QuarterCarParameters(), new), (first, new, QuarterCarParameters())):
        assert _one_step_error(right, states, roads, step) < 1e-9 * scale
        assert _one_step_error(wrong, states, roads, step) > 1e-6 * scale
    kt = np.where(np.arange(x2.size) < first, QuarterCarParameters().tire_stiffness, 90000.0)
    got = recording_metrics(output)
    expected = _tire_figures(kt, QuarterCarParameters().static_tire_load_n, x2, x3)
    for name in ("max_dynamic_tire_force_n", "rms_dynamic_tire_force_n", "rms_dynamic_tire_load_pct"):
        assert got[name] == pytest.approx(expected[name], rel=1e-9), name
    # At half the stiffness from 0.3 s on, the RMS is well below that of the start's stiffness throughout.
    assert got["rms_dynamic_tire_force_n"] < 0.9 * _tire_figures(
        QuarterCarParameters().tire_stiffness, 1.0, x2, x3)["rms_dynamic_tire_force_n"]


def test_a_realtime_plant_answers_a_live_change_and_integrates_with_it(runner, tmp_path):
    """In realtime the plant serves its parameter services between steps only when a request waits
    (polling.PendingWork): the change is answered, recorded, and in force from a sample of the run."""
    scenario = Scenario(profile="sine", controller="pid", duration=1.0, mode="realtime")
    output, _ = tuned_run(runner, tmp_path, scenario, "plant", "tire_stiffness", 90000.0, at_s=None)
    changes = [json.loads(line) for line in read_recording(output).topics[PARAMETER_CHANGES]["data"]]
    assert [(c["node"], c["name"], c["value"]) for c in changes] == [("/plant", "tire_stiffness", 90000.0)]
    run = load_run(output)
    assert run.warnings == []
    (first, values), = run.params_in_force[1:]
    assert 0 < first < 1000 and values.tire_stiffness == 90000.0


def test_a_composed_runs_live_change_is_recorded_and_its_metrics_say_they_use_the_value_before_it(runner, tmp_path):
    """Every node in one container process: the recorder records the change as a separate one does; its samples are
    all on sim time, which the change's wall-clock stamp is not on, so the metrics say which value they use. 3 s: a
    composed run steps fast, and the change's parameter event must reach the recorder before the run ends."""
    scenario = Scenario(profile="sine", controller="pid", duration=3.0, sets={"start_time": 0.1})
    output, _ = tuned_run(runner, tmp_path, scenario, "plant", "tire_stiffness", 90000.0, composed=True)
    changes = [json.loads(line) for line in read_recording(output).topics[PARAMETER_CHANGES]["data"]]
    assert [(c["node"], c["name"], c["value"]) for c in changes] == [("/plant", "tire_stiffness", 90000.0)]
    assert any("tire_stiffness changed to 90000.0" in w and "its metrics use the value before it" in w
               for w in load_run(output).warnings)


def test_a_half_car_run_whose_plant_changed_live_says_its_metrics_use_the_start_values(runner, tmp_path):
    scenario = Scenario(profile="bump", controller="passive", duration=1.0, sets={"model": "half"})
    output, _ = tuned_run(runner, tmp_path, scenario, "plant", "body_mass", 250.0)
    counts = read_recording(output).message_counts   # a half car across processes: each corner's controller
    for corner in CORNERS["half"]:                   # answered every step on its own topic
        assert counts[f"/actuator/{corner}/force_stamped"] == 1000, corner
    assert any("body_mass changed during the run" in w and "half car's metrics use the values at its start" in w
               for w in load_run(output).warnings)
