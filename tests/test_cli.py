"""The quartercar command as a user runs it: simulate, metrics, replay, compare, loop, bad input."""
import json
import os
import subprocess

import numpy as np
import pytest
from cli_in_process import main_captured as in_process_captured

from quartercar_analysis.offline import run_offline
from quartercar_controller.pid import PidController, PidSettings
from quartercar_plant.model import QuarterCarParameters
from quartercar_recording.reader import read_recording
from quartercar_scenario.cpu_layout import available_cpus, cpu_layout, describe
from road_profile.roads import make_road

FOUNDATION_KEYS = {"rise_time_s", "settling_time_s", "overshoot_pct", "steady_state_error_m",
                   "peak_body_displacement_m", "rms_body_accel_mps2", "max_suspension_travel_m",
                   "max_dynamic_tire_force_n", "rms_force_n", "peak_force_n", "steps", "sim_time_s", "wall_time_s"}


def quartercar(*args, timeout=180):
    return subprocess.run(["quartercar", *args], capture_output=True, text=True, timeout=timeout)


def in_process(capsys, *args):
    """`quartercar ARGS` through the command's main() in this process, as the command would print it: for the verbs
    that start no process (loop, metrics, compare) and input refused before any process starts, without an
    interpreter's start-up and imports each time. The console script itself is run by the pinned run and a few
    of the bad-input cases here."""
    from quartercar_cli.main import main

    capsys.readouterr()
    try:
        code = main(list(args))
    except SystemExit as exit_:  # argparse's own refusals
        code = exit_.code
    out, err = capsys.readouterr()
    return subprocess.CompletedProcess(["quartercar", *args], code, out, err)


@pytest.fixture(scope="module")
def step_run(tmp_path_factory):
    """A 2 s step/PID run, the nodes composed in this process (--engine inprocess): what simulate prints and
    records is the question of the tests that read it; the default engine's separate processes are crossed by
    the pinned and the unstable runs here."""
    path = tmp_path_factory.mktemp("runs") / "step-pid.mcap"
    result = in_process_captured("simulate", "--profile", "step", "--controller", "pid", "--duration", "2",
                                 "--engine", "inprocess", "--output", str(path), "--json")
    assert result.returncode == 0, result.stderr
    return path, json.loads(result.stdout)


@pytest.fixture(scope="module")
def pi_replay(step_run, tmp_path_factory):
    """The step_run's road replayed (--road-from) under PI: the same road, another loop (composed in this process
    too)."""
    source, _ = step_run
    path = tmp_path_factory.mktemp("replay") / "replay-pi.mcap"
    result = in_process_captured("simulate", "--road-from", str(source), "--controller", "pi", "--duration", "2",
                                 "--engine", "inprocess", "--output", str(path), "--json")
    assert result.returncode == 0, result.stderr
    return path, json.loads(result.stdout)


def test_simulate_prints_every_foundation_metric_and_metrics_reads_the_same_from_the_file(step_run, capsys):
    path, live = step_run
    assert FOUNDATION_KEYS <= set(live)
    # The printed figures against the offline loop (the plant's engine without ROS, as test_sweep.py uses),
    # each computed here with numpy from its trajectory.
    ref = run_offline(QuarterCarParameters(), make_road("step"), PidController(PidSettings()), 2.0)
    x1, x2, force = ref.body_displacement_m, ref.wheel_displacement_m, ref.force_n
    assert live["steps"] == ref.time_s.size == 2000
    assert live["sim_time_s"] == pytest.approx(ref.time_s[-1] + (ref.time_s[1] - ref.time_s[0]), abs=1e-12)
    assert live["peak_body_displacement_m"] == pytest.approx(np.max(np.abs(x1)), abs=1e-9)
    assert live["steady_state_error_m"] == pytest.approx(x1[-1], abs=1e-9)
    assert live["max_suspension_travel_m"] == pytest.approx(np.max(np.abs(x1 - x2)), abs=1e-9)
    assert live["rms_force_n"] == pytest.approx(np.sqrt(np.mean(force ** 2)), abs=1e-6)
    assert live["peak_force_n"] == pytest.approx(np.max(np.abs(force)), abs=1e-6)
    again = in_process(capsys, "metrics", str(path), "--json")
    assert again.returncode == 0, again.stderr
    from_file = json.loads(again.stdout)
    for key in FOUNDATION_KEYS:
        assert from_file[key] == live[key], key


def test_road_from_replays_the_same_road_exactly(step_run, pi_replay):
    source, _ = step_run
    replay, metrics = pi_replay
    a, b = read_recording(str(source)), read_recording(str(replay))
    np.testing.assert_array_equal(a.topics["/plant/road"]["position"], b.topics["/plant/road"]["position"])
    assert not np.array_equal(a.topics["/plant/joint_states"]["position"], b.topics["/plant/joint_states"]["position"])
    assert metrics["rise_time_s"] is not None  # step metrics use the source road's shape


def test_a_run_pinned_to_cpus_records_the_same_data(step_run, tmp_path):
    source, _ = step_run
    pinned = tmp_path / "pinned.mcap"
    result = quartercar("simulate", "--profile", "step", "--controller", "pid", "--duration", "0.6", "--pin-cpus",
                        "--output", str(pinned))
    assert result.returncode == 0, result.stderr
    # the layout itself is unit-tested (test_cpu_layout.py); here: simulate applies and reports it
    expected = describe(cpu_layout(["recorder", "road", "pid_controller", "plant"], available_cpus()))
    assert f"CPUs: {expected}\n" in result.stdout
    # A lockstep run is deterministic, whichever engine runs it: the pinned 0.6 s across processes is the first
    # 0.6 s of the unpinned 2 s composed (the step at 0.5 s).
    a, b = read_recording(str(source)), read_recording(str(pinned))
    for topic in ("/plant/joint_states", "/actuator/force_stamped"):
        for field in ("position", "effort"):
            assert b.topics[topic][field].shape[0] == 600
            np.testing.assert_array_equal(a.topics[topic][field][:600], b.topics[topic][field])
    assert np.max(np.abs(b.topics["/plant/joint_states"]["position"][:, 0])) > 0.01  # the body moved


def test_compare_prints_side_by_side_with_differences(step_run, pi_replay, tmp_path, capsys):
    (source, _), (replay, _) = step_run, pi_replay
    plot = tmp_path / "cmp.png"
    result = in_process(capsys, "compare", str(source), str(replay), "--plot", str(plot))
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0].split() == ["metric", "step-pid.mcap", "replay-pi.mcap", "replay-pi.mcap", "-", "step-pid.mcap"]
    rows = {line.split()[0]: line.split()[1:] for line in lines[2:] if line.strip()}
    # Each run's figures and B - A, computed here from the two recordings with numpy.
    a, b = (read_recording(str(path)).topics["/plant/joint_states"] for path in (source, replay))
    x1, x2, force = (lambda s: s["position"][:, 0]), (lambda s: s["position"][:, 1]), (lambda s: s["effort"][:, 0])
    for metric, of in (("peak_body_displacement_m", lambda s: np.max(np.abs(x1(s)))),
                       ("rms_force_n", lambda s: np.sqrt(np.mean(force(s) ** 2))),
                       ("max_suspension_travel_m", lambda s: np.max(np.abs(x1(s) - x2(s))))):
        first, second, difference = (float(cell) for cell in rows[metric])
        assert abs(of(b) - of(a)) > 1e-3 * abs(of(a))          # the two runs differ
        assert first == pytest.approx(of(a), rel=1e-4), metric    # printed to 5 significant digits
        assert second == pytest.approx(of(b), rel=1e-4), metric
        assert difference == pytest.approx(of(b) - of(a), rel=1e-4), metric
    assert rows["steps"] == ["2000", "2000", "0"]
    assert plot.stat().st_size > 10_000


def test_loop_reproduces_the_report_pi_row(capsys):
    import control

    result = in_process(capsys, "loop", "--controller", "pi", "--json")
    assert result.returncode == 0, result.stderr
    loop = json.loads(result.stdout)
    # The same loop built here from the plant's equations of motion (Table 1; +F on the body, -F on the wheel,
    # y = x1) in state space, under C = kp + ki/s, unity feedback, stepped and read by python-control.
    mb, mu, ks, cs, kt, ct = 300.0, 50.0, 18000.0, 1200.0, 180000.0, 800.0
    plant = control.ss([[0, 1, 0, 0], [-ks / mb, -cs / mb, ks / mb, cs / mb],
                        [0, 0, 0, 1], [ks / mu, cs / mu, -(ks + kt) / mu, -(cs + ct) / mu]],
                       [[0], [1 / mb], [0], [-1 / mu]], [[1, 0, 0, 0]], [[0]])
    closed = control.feedback(control.tf([2044.0, 29116.0], [1.0, 0.0]) * plant, 1)
    reference = control.step_info(closed, T=np.linspace(0.0, 20.0, 50_001))  # 0.4 ms; final value: the DC gain
    assert loop["rise_time_s"] == pytest.approx(reference["RiseTime"], abs=5e-4)
    assert loop["settling_time_s"] == pytest.approx(reference["SettlingTime"], abs=5e-4)
    assert loop["overshoot_pct"] == pytest.approx(reference["Overshoot"], abs=1e-3)
    # The report's PI row (1.07 s / 2.78 s / 0.944 %) is read off the report's own loop (+F on both masses, on
    # x1 - x2: LOOP.md; test_loop.py reproduces it within 0.07 pp). This physical x1 loop gives 1.090 s / 2.783 s /
    # 0.57 %: 1.9 % off in rise time and 0.37 pp in overshoot, so these are the honest tolerances here.
    assert loop["rise_time_s"] == pytest.approx(1.07, rel=0.02)
    assert loop["settling_time_s"] == pytest.approx(2.78, rel=0.002)
    assert abs(loop["overshoot_pct"] - 0.944) < 0.4


def test_loop_report_plant_form_on_the_deflection_is_the_report_p_row(capsys):
    physical = json.loads(in_process(capsys, "loop", "--controller", "p", "--json").stdout)
    result = in_process(capsys, "loop", "--controller", "p", "--plant-form", "report", "--set",
                        "measurement=suspension_deflection", "--json")
    assert result.returncode == 0, result.stderr
    loop = json.loads(result.stdout)
    assert sorted(loop) == sorted(physical)            # the same keys as the default form's
    assert loop["rise_time_s"] == pytest.approx(0.132, rel=0.02)
    assert loop["settling_time_s"] == pytest.approx(2.17, rel=0.02)
    assert abs(loop["overshoot_pct"] - 55.4) <= 0.5
    assert abs(physical["overshoot_pct"] - 55.4) > 4.5   # the P row is not the physical x1 loop


def test_unstable_gains_stop_the_run_with_a_clear_message(tmp_path, capsys):
    # The report's other plant under PI grows without bound; divergence_limit 0.1 m stops it at 1.4 s. The nodes
    # composed in this process (--engine inprocess): the plant node's stop and simulate's message are the question,
    # not the process boundary (the pinned run crosses it).
    unstable = ["--profile", "step", "--controller", "pi", "--duration", "20", "--set", "suspension_stiffness=1800",
                "--set", "unsprung_mass=90", "--set", "tire_stiffness=170000", "--set", "tire_damping=900",
                "--set", "divergence_limit=0.1", "--json"]
    path = tmp_path / "unstable.mcap"
    result = in_process_captured("simulate", *unstable, "--engine", "inprocess", "--output", str(path))
    assert result.returncode == 3
    assert "state diverged at t=" in result.stderr and "Traceback" not in result.stderr
    assert "beyond divergence_limit=0.1 m" in result.stderr
    metrics = json.loads(result.stdout)
    assert metrics["diverged"] is True and metrics["overshoot_pct"] is None
    recording = read_recording(str(path))
    assert recording.complete                       # finalized, and it keeps the divergence
    states, road = recording.topics["/plant/joint_states"], recording.topics["/plant/road"]
    assert np.max(np.abs(states["position"][:, 0] - road["position"][:, 0])) > 0.09
    # --engine offline prints what the nodes print, and takes the plant's loop parameters too.
    offline = in_process(capsys, "simulate", *unstable, "--engine", "offline", "--output",
                         str(tmp_path / "offline.mcap"))
    assert offline.returncode == 3
    assert [line for line in offline.stderr.splitlines() if "diverged at" in line] == \
        [line for line in result.stderr.splitlines() if "diverged at" in line]
    untimed = {"wall_time_s", "steps_per_s", "answer_wait_p50_us", "answer_wait_p99_us", "recorded_fraction",
               "recording", "controller_compute_p50_us", "controller_compute_p99_us"}
    assert {k: v for k, v in json.loads(offline.stdout).items() if k not in untimed} == \
        {k: v for k, v in metrics.items() if k not in untimed}
    assert 1000 < metrics["steps"] < 2000


# Asked of main() in this process, except this one, through the console script: the entry point's own exit code
# and stderr. busy_wait only the plant node refuses, once started: its nodes composed in this process (how a node
# process's refusal becomes simulate's one line is test_user_inputs.py's start-up test).
THROUGH_THE_CONSOLE_SCRIPT = {"--duration -1"}


@pytest.mark.parametrize("args,message", [
    (["simulate", "--set", "stiffness=1"], "--set stiffness: no node declares 'stiffness'"),
    (["simulate", "--set", "kp"], "--set expects NAME=VALUE"),
    (["simulate", "--duration", "-1"], "--duration must be a finite number > 0 s, got -1.0"),
    (["simulate", "--duration", "inf"], "--duration must be a finite number > 0 s, got inf"),
    (["simulate", "--time-step", "inf"], "--time-step must be finite, got inf"),
    (["simulate", "--road-from", "/no/such.mcap"], "--road-from /no/such.mcap: no such file"),
    (["metrics", "/no/such.mcap"], "/no/such.mcap"),
    (["simulate", "--composed", "--pin-cpus"], "--pin-cpus places separate node processes"),
    (["simulate", "--rt-priority", "60"], "--rt-priority sets the scheduling of a realtime run"),
    (["simulate", "--mode", "realtime", "--rt-priority", "100"], "--rt-priority must be 0..99, got 100"),
    (["simulate", "--mode", "realtime", "--set", "busy_wait=0.0006", "--engine", "inprocess"],
     "busy_wait must be at most half the time_step (0.0005 s), got 0.0006"),
])
def test_bad_input_is_one_line_and_exit_2(args, message, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # where a default recording name would be reserved
    if " ".join(args[1:]) in THROUGH_THE_CONSOLE_SCRIPT:
        result = quartercar(*args)
    else:
        result = in_process_captured(*args)
    assert result.returncode == 2
    assert message in result.stderr
    assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("domain", ["233", "seven", "-1"])
def test_a_ros_domain_id_outside_0_to_232_is_one_line_and_exit_2(domain, tmp_path, capsys, monkeypatch):
    if domain == "seven":  # through the console script; the others through main() here (no process is started)
        result = subprocess.run(["quartercar", "simulate", "--duration", "1"],
                                env={**os.environ, "ROS_DOMAIN_ID": domain}, capture_output=True, text=True,
                                timeout=60, cwd=tmp_path)
    else:
        monkeypatch.chdir(tmp_path)
        monkeypatch.setenv("ROS_DOMAIN_ID", domain)
        result = in_process(capsys, "simulate", "--duration", "1")
    assert result.returncode == 2
    assert result.stderr.strip() == f"quartercar: error: ROS_DOMAIN_ID must be an integer 0..232, got {domain!r}"
    assert list((tmp_path / "runs").iterdir()) == []  # the default name it reserved is given back


def test_a_scenario_file_runs_like_its_flags_and_a_bad_one_names_file_and_line(tmp_path, capsys):
    # The nodes composed in this process (--engine inprocess), the refusals through main() here: what the file
    # means is the question, not the engine or the process boundary.
    path = tmp_path / "sine-p.yaml"
    path.write_text("profile: sine\ncontroller: p\nduration: 1.0\nset:\n  sprung_mass: 300.0\n")
    result = in_process_captured("simulate", "--scenario", str(path), "--engine", "inprocess", "--output",
                                 str(tmp_path / "s.mcap"), "--json")
    assert result.returncode == 0, result.stderr
    metrics = json.loads(result.stdout)
    assert metrics["steps"] == 1000
    metadata = read_recording(str(tmp_path / "s.mcap")).metadata
    assert json.loads(metadata["quartercar.parameters.road"]["profile"]) == "sine"
    assert json.loads(metadata["quartercar.parameters.p_controller"]["ki"]) == 0.0
    assert json.loads(metadata["quartercar.parameters.plant"]["sprung_mass"]) == 300.0

    both = in_process(capsys, "simulate", "--scenario", str(path), "--duration", "3")
    assert both.returncode == 2 and "drop --duration" in both.stderr
    path.write_text("profile: sine\ncontroller: p\n  duration: 1.0\n")
    bad = in_process(capsys, "simulate", "--scenario", str(path))
    assert bad.returncode == 2 and f"{path}:3: malformed YAML" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1 and "Traceback" not in bad.stderr
