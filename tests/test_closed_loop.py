"""The closed loop in lockstep, as separate processes (road, plant, controller, recorder), in one container process
and composed in this process for the tests about its numbers."""
import os

import numpy as np
import pytest

from quartercar_analysis.offline import run_offline
from quartercar_analysis.recording_metrics import load_run, metrics_of
from quartercar_controller.passive import PassiveController
from quartercar_controller.pid import PidController, PidSettings
from quartercar_plant.model import QuarterCarParameters
from quartercar_plant.stepping import LATE_THRESHOLD_S
from quartercar_recording.reader import read_recording
from quartercar_scenario.runner import Runner
from quartercar_scenario.scenario import Scenario
from road_profile.roads import make_road

NON_TABLE1 = {"sprung_mass": 250.0, "unsprung_mass": 35.0, "suspension_stiffness": 25000.0,
              "suspension_damping": 1800.0, "tire_stiffness": 150000.0, "tire_damping": 300}


def offline_reference(profile, controller, params, duration, gains=None, road_values=None):
    road = make_road(profile, **(road_values or {}))
    if controller == "passive":
        control = PassiveController()
    else:
        control = PidController(PidSettings(**(gains or {})))
    return run_offline(params, road, control, duration)


TWICE_S = 0.6
TWICE_ROAD = {"start_time": 0.1}  # the step comes at 0.1 s


@pytest.fixture(scope="module")
def two_step_runs(runner, inprocess_runner, tmp_path_factory):
    """The same lockstep step/PID scenario run twice, across processes, then composed in this process: (first clock
    repeats, recording, path) each. The first is the one across processes."""
    directory = tmp_path_factory.mktemp("twice")
    scenario = Scenario(profile="step", controller="pid", duration=TWICE_S, sets=TWICE_ROAD)
    runs = [each.run(scenario, str(directory / f"{name}.mcap")) for each, name in ((runner, "a"),
                                                                                  (inprocess_runner, "b"))]
    assert [run.status for run in runs] == ["finished", "finished"]
    return [(run.plant_summary["first_clock_repeats"], read_recording(run.output), run.output) for run in runs]


@pytest.mark.parametrize("profile,controller,sets,processes", [
    ("step", "pid", {}, True),
    ("sine", "p", {}, False),
    ("ramp-step-ramp", "passive", NON_TABLE1, False),
])
def test_lockstep_run_equals_the_offline_loop(two_step_runs, inprocess_runner, tmp_path, profile, controller, sets,
                                              processes):
    duration = TWICE_S if processes else 1.5
    if processes:  # the first of the two runs, across processes (the same scenario)
        output = two_step_runs[0][2]
    else:
        scenario = Scenario(profile=profile, controller=controller, duration=duration, sets=sets)
        result = inprocess_runner.run(scenario, str(tmp_path / "run.mcap"))
        assert result.status == "finished"
        output = result.output
    run = load_run(output)
    params = QuarterCarParameters(**{k: float(v) for k, v in sets.items()})
    gains = {"p": {"ki": 0.0, "kd": 0.0}, "pid": {}}.get(controller)
    ref = offline_reference(profile, controller, params, duration, gains, TWICE_ROAD if processes else None)
    t = run.trajectory
    assert t.time_s.size == round(duration * 1000)
    np.testing.assert_allclose(t.time_s, ref.time_s, rtol=0, atol=1e-12)
    assert np.max(np.abs(t.body_displacement_m - ref.body_displacement_m)) < 1e-9
    assert np.max(np.abs(t.wheel_displacement_m - ref.wheel_displacement_m)) < 1e-9
    assert np.max(np.abs(t.force_n - ref.force_n)) < 1e-6
    assert np.max(np.abs(t.road_m - ref.road_m)) < 1e-12
    assert run.params == params                    # the recording carries the plant's parameters


def test_every_step_is_recorded(two_step_runs):
    # The plant sends its first /clock again when the road's first answer did not come (a match still
    # settling on a loaded machine); the road then answers it again with both samples.
    repeats, recording, _ = two_step_runs[0]
    counts = recording.message_counts
    steps = round(TWICE_S * 1000)
    for topic in ("/plant/joint_states", "/plant/imu", "/plant/road", "/actuator/force",
                  "/actuator/force_stamped"):
        assert counts[topic] == steps, topic
    assert counts["/clock"] == steps + repeats
    assert counts["/road/sample"] == steps + 1 + 2 * repeats  # t_0 and t_1 answer the first clock


def test_two_lockstep_runs_record_identical_data(two_step_runs):
    # One run across processes, one composed in this process: a lockstep run's data is the scenario's alone.
    (_, first, _), (_, second, _) = two_step_runs
    for topic in ("/plant/joint_states", "/plant/imu", "/plant/road", "/actuator/force_stamped", "/clock"):
        a, b = first.topics[topic], second.topics[topic]
        for column in a:
            if column in ("log_time_ns", "publish_time_ns"):
                continue  # reception times, not data
            if topic == "/clock":  # a repeated first clock (see above) is the same clock again
                a_col, b_col = (np.unique(np.asarray(x[column])) for x in (a, b))
            else:
                a_col, b_col = np.asarray(a[column]), np.asarray(b[column])
            np.testing.assert_array_equal(a_col, b_col, err_msg=f"{topic} {column}")


def test_metrics_of_a_pid_step(inprocess_runner, tmp_path):
    result = inprocess_runner.run(Scenario(profile="step", controller="pid", duration=6.0), str(tmp_path / "run.mcap"))
    metrics = metrics_of(load_run(result.output))
    ref = offline_reference("step", "pid", QuarterCarParameters(), 6.0)
    assert metrics["steps"] == 6000
    assert metrics["peak_body_displacement_m"] == pytest.approx(np.max(np.abs(ref.body_displacement_m)), abs=1e-9)
    assert metrics["steady_state_error_m"] == pytest.approx(ref.body_displacement_m[-1], abs=1e-9)
    assert abs(metrics["steady_state_error_m"]) < 2e-3       # integral action brings x1 back
    assert metrics["rms_force_n"] == pytest.approx(np.sqrt(np.mean(ref.force_n ** 2)), abs=1e-6)


def test_short_realtime_run_reports_its_lateness_and_runs_on_where_sched_fifo_is_refused(realtime_slot, module_domain,
                                                                                        tmp_path,
                                                                                         monkeypatch):
    def refuse(*_args):
        raise PermissionError(1, "Operation not permitted")
    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    niced: dict[int, tuple[int, str]] = {}  # process or thread id -> (nice, its name then)
    set_priority = os.setpriority

    def record_nice(which, pid, nice):
        with open(f"/proc/{pid}/comm") as stream:
            niced[pid] = (nice, stream.read().strip())
        set_priority(which, pid, nice)
    monkeypatch.setattr(os, "setpriority", record_nice)
    lines: list[str] = []
    runner = Runner(domain_id=module_domain, log=lines.append)  # realtime's default: SCHED_FIFO if permitted
    try:
        result = runner.run(Scenario(profile="sine", controller="pid", duration=1.0, mode="realtime"),
                            str(tmp_path / "rt.mcap"))
    finally:
        runner.close()
    assert len([line for line in lines if "SCHED_FIFO is not permitted" in line and "normal priority" in line]) == 1
    assert [line for line in lines
            if line.startswith("realtime: the nodes run at SCHED_OTHER, every node but the plant at nice 10")]
    assert {p.spec.name: niced.get(p.process.pid, (0, ""))[0] for p in runner.current} == {
        "recorder": 10, "road": 10, "pid_controller": 10, "plant": 0}
    # The recorder thread by thread: its Fast DDS threads too, but not the receive threads, which take the log time.
    names = [name for _, name in niced.values()]
    assert any(name.startswith("dds.ev.") for name in names), names
    assert not [name for name in names if name.startswith(("dds.shm.", "dds.udp.")) and name != "dds.shm.wdog"], names
    summary = result.plant_summary
    steps, late = summary["steps"], summary["late_steps"]
    assert steps == 1000 and 0 <= late <= steps
    assert summary["late_steps_pct"] == pytest.approx(100.0 * late / steps, abs=1e-12)
    # The lateness of every step is in one histogram: its 99th percentile is past the late threshold exactly
    # when more than 1 % of the steps are late, and no percentile is past its largest value.
    assert 0 <= summary["jitter_p50_us"] <= summary["jitter_p99_us"] <= summary["jitter_max_us"]
    assert (late > steps / 100) == (round(summary["jitter_p99_us"]) > round(LATE_THRESHOLD_S * 1e6)), summary
    assert summary["drift_s"] * 1e6 <= summary["jitter_max_us"]   # the last step's lateness
    assert 0 <= summary["latency_p50_us"] <= summary["latency_p99_us"]   # the controller answered states
    # (No check of controller_timeouts: beside the other test worker the 20 ms watchdog can trip; timing is bench's.)
    # The log time is when each state reached the recorder (the sample info's received timestamp, as rosbag2 logs
    # it): never before its publish. How soon after is a timing, which the bench measures on a quiet machine (p99
    # of log_time - stamp, `python -m bench --only realtime`): beside the other test worker the median reception
    # delay reached 4.5 ms once with the recorder on UDP.
    states = read_recording(result.output).topics["/plant/joint_states"]
    received_after_ns = np.asarray(states["log_time_ns"]) - np.asarray(states["publish_time_ns"])
    assert np.all(received_after_ns >= 0)


@pytest.fixture(scope="module")
def composed_runner(module_domain):
    """The nodes in one container process: the orchestrator's protocol with the recorder, as across processes."""
    r = Runner(log=lambda *_: None, composed=True)
    yield r
    r.close()


def test_another_recorders_status_on_the_domain_is_not_taken_for_this_runs(composed_runner, tmp_path):
    # A stranger (or a ghost of an earlier run) claims every publisher seen and far more messages than the run has:
    # taken for this run's recorder, it would start the plant early and end the run before the recording is whole.
    import json

    from std_msgs.msg import String

    from quartercar_common import contract

    runner = composed_runner
    node = runner._ros()
    claims = {t: 10**6 for t in contract.TOPIC_TYPES}
    stranger = node.create_publisher(String, "/recorder/status", contract.latched_qos())
    stranger.publish(String(data=json.dumps({"output": str(tmp_path / "elsewhere.mcap"), "message_counts": claims,
                                             "publisher_counts": claims, "metadata_records": 99})))
    try:
        result = runner.run(Scenario(profile="step", controller="pid", duration=0.5), str(tmp_path / "run.mcap"))
    finally:
        node.destroy_publisher(stranger)
    assert result.recorder_counts[contract.PLANT_JOINT_STATES] == 500
    assert len(read_recording(result.output).topics[contract.PLANT_JOINT_STATES]["stamp_s"]) == 500
