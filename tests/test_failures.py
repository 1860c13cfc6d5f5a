"""Dead nodes and bad commands: clear messages, safe fallbacks, no orphans."""
import math
import os
import signal
import subprocess
import time

import pytest
from cli_in_process import main_captured

from quartercar_scenario.executables import find_executable as node_executable
from quartercar_scenario.runner import ProcessRun, RunError, Runner
from quartercar_scenario.scenario import Scenario

# Nodes started by hand are started as `ros2 run` starts them (the executable it finds and execs), without the ros2
# command's own interpreter each time: test_manual_run.py and test_user_inputs.py start nodes through ros2 run.


@pytest.fixture(scope="module")
def runner(module_domain):
    """These failures' realtime runs at normal scheduling, as their rules were measured: at SCHED_FIFO (realtime's
    default where permitted), beside the other test worker, the catch-up after a pause lost the controller, and
    a later run's parameter reads timed out, in two CI runs (not understood yet)."""
    r = Runner(log=lambda *_: None, rt_priority=0)
    yield r
    r.close()


def alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as stat:
        return stat.read().split()[2] != "Z"


def test_dead_plant_is_reported_and_the_other_nodes_stop(runner, tmp_path, monkeypatch):
    """SIGKILL the plant mid-run: simulate raises a one-line error and no node is left behind."""
    original = ProcessRun.wait
    state = {"killed": False}

    def wait_and_kill(run, predicate, timeout, what, processes):
        if what == "the plant to finish" and not state["killed"]:
            plant = next(p for p in runner.current if p.spec.name == "plant")
            time.sleep(0.5)
            plant.process.kill()
            state["killed"] = True
            state["others"] = [p.process for p in runner.current if p.spec.name != "plant"]
        return original(run, predicate, timeout, what, processes)

    monkeypatch.setattr(ProcessRun, "wait", wait_and_kill)
    with pytest.raises(RunError, match=r"plant exited with code -9"):
        runner.run(Scenario(profile="step", controller="pid", duration=30.0), str(tmp_path / "dead.mcap"))
    for process in state["others"]:
        assert process.poll() is not None            # stopped by the runner, not hanging
    from quartercar_recording.reader import read_recording
    assert read_recording(str(tmp_path / "dead.mcap")).complete   # the recorder finalized its file


def cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as stat:
        fields = stat.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime


def test_after_the_plant_dies_the_controller_and_recorder_idle_and_stop_on_request(tmp_path):
    """No busy loop waiting for a plant that is gone, and SIGTERM still stops them (no hang)."""
    def start(package, executable, *args):
        return subprocess.Popen([node_executable(package, executable), "--ros-args", *args],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)

    others = {"pid_controller": start("quartercar_controller", "pid_controller", "-p", "use_sim_time:=true"),
              "road": start("road_profile", "road_node", "-p", "use_sim_time:=true"),
              "recorder": start("quartercar_recording", "recorder_node", "-p", "use_sim_time:=true",
                                "-p", f"output:={tmp_path}/dead_plant.mcap")}
    plant = start("quartercar_plant", "plant_node", "-p", "duration:=600.0", "-p", "autostart:=true",
                  "-p", "min_state_subscribers:=2")
    try:
        deadline, output = time.monotonic() + 60, tmp_path / "dead_plant.mcap"
        while not (output.exists() and output.stat().st_size > 50_000):  # a few closed chunks: it is stepping
            assert time.monotonic() < deadline and plant.poll() is None, "the loop never started"
            time.sleep(0.2)
        plant.kill()
        plant.wait(10)
        time.sleep(1.0)
        before = {name: cpu_seconds(p.pid) for name, p in others.items()}
        window_s = 2.0
        time.sleep(window_s)
        for name, process in others.items():
            used = (cpu_seconds(process.pid) - before[name]) / window_s
            assert used < 0.25, f"{name} uses {used:.0%} of a CPU with no plant"   # spinning would be ~100 %
        for process in others.values():
            process.send_signal(signal.SIGTERM)
        for name, process in others.items():
            _, err = process.communicate(timeout=15)
            assert process.returncode == 0 and "Traceback" not in err, (name, err[-300:])
    finally:
        for process in [plant, *others.values()]:
            if process.poll() is None:
                process.kill()
                process.wait()
    from quartercar_recording.reader import read_recording
    assert read_recording(str(tmp_path / "dead_plant.mcap")).complete


def while_stepping(runner, monkeypatch, after_s: float, action) -> None:
    """Call action(runner.current) `after_s` after the plant's `started` event (it has found its peers).

    Not from /plant/start: on a loaded machine the plant can take longer than `after_s` to see the
    road, and a road killed before that leaves the plant waiting out its startup_timeout instead.
    """
    original = ProcessRun.wait

    def wait_and_act(run, predicate, timeout, what, processes):
        if what == "the plant to finish":
            original(run, lambda: run.events.started() or predicate(), timeout, "the plant to start", processes)
            time.sleep(after_s)
            action(runner.current)
        return original(run, predicate, timeout, what, processes)

    monkeypatch.setattr(ProcessRun, "wait", wait_and_act)


def kill_while_stepping(runner, monkeypatch, name: str, after_s: float) -> None:
    """SIGKILL node `name` `after_s` after the plant's `started` event."""
    while_stepping(runner, monkeypatch, after_s,
                   lambda nodes: next(p for p in nodes if p.spec.name == name).process.kill())


def test_dead_road_stops_a_lockstep_run_with_a_clear_message(runner, tmp_path, monkeypatch):
    kill_while_stepping(runner, monkeypatch, "road", 0.5)
    result = runner.run(Scenario(profile="step", controller="pid", duration=60.0), str(tmp_path / "noroad.mcap"))
    assert result.status == "road_lost"
    assert "the road did not answer step" in result.message and "road exited with code -9" in result.message


def test_killing_simulate_leaves_no_node_behind(tmp_path):
    output = tmp_path / "orphan.mcap"
    simulate = subprocess.Popen(["quartercar", "simulate", "--duration", "120", "--output", str(output)],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    def children_of_simulate() -> set[int]:
        out = subprocess.run(["pgrep", "-P", str(simulate.pid)], capture_output=True, text=True).stdout
        return {int(p) for p in out.split()}

    deadline = time.monotonic() + 60
    children = set()
    while time.monotonic() < deadline and len(children) < 4:  # the node processes are simulate's children
        children = children_of_simulate()
        time.sleep(0.2)
    assert len(children) >= 4, "road, controller, recorder and plant should be running"
    simulate.send_signal(signal.SIGKILL)
    simulate.wait()
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline and any(alive(p) for p in children):
        time.sleep(0.2)
    assert not any(alive(p) for p in children)


def test_nan_and_out_of_range_forces_never_reach_the_state(tmp_path):
    """An external controller that publishes plain Float64 garbage: rejected or clamped, counted."""
    import numpy as np
    import rclpy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    from quartercar_common import contract
    from quartercar_recording.reader import read_recording

    output = tmp_path / "garbage.mcap"
    env = dict(os.environ)
    procs = [subprocess.Popen([node_executable("road_profile", "road_node"), "--ros-args", "-p", "use_sim_time:=true"],
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL),
             subprocess.Popen([node_executable("quartercar_recording", "recorder_node"), "--ros-args",
                               "-p", f"output:={output}"], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)]
    own_context = not rclpy.ok()
    if own_context:
        rclpy.init()
    node = rclpy.create_node("garbage_controller")
    publisher = node.create_publisher(Float64, contract.ACTUATOR_FORCE, contract.loop_qos())
    answers = iter([math.nan, math.inf, -math.inf, 1e9, -1e9] * 200)
    node.create_subscription(JointState, contract.PLANT_JOINT_STATES,
                             lambda m: publisher.publish(Float64(data=next(answers, 0.0))), contract.loop_qos())
    # answer_timeout 10 s: this test is about the values; a slow step (Fast DDS can freeze for 1-2 s after
    # an earlier test's SIGKILL) must not make the plant drop the controller.
    plant = subprocess.Popen([node_executable("quartercar_plant", "plant_node"), "--ros-args", "-p", "duration:=0.5",
                              "-p", "min_state_subscribers:=2", "-p", "actuator_force_limit:=500.0",
                              "-p", "answer_timeout:=10.0"], env=env,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while plant.poll() is None and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.01)
        assert plant.returncode == 0
        procs[1].wait(15)   # the recorder closes its file once it has the run's last messages (stop_after_run)
    finally:
        for p in procs:
            p.send_signal(signal.SIGINT)
        for p in procs:
            p.wait(15)
        node.destroy_node()
        if own_context:
            rclpy.try_shutdown()
    rec = read_recording(str(output))
    effort = rec.topics["/plant/joint_states"]["effort"][:, 0]
    assert np.all(np.isfinite(rec.topics["/plant/joint_states"]["position"]))
    assert np.all(np.isfinite(effort)) and np.max(np.abs(effort)) == 500.0
    import json
    finished = next(json.loads(s) for s in rec.topics["/plant/events"]["data"] if '"finished"' in s)
    assert finished["rejected_forces"] == 300 and finished["clamped_forces"] == 200


def test_dead_road_in_realtime_is_held_with_a_warning(runner, tmp_path, monkeypatch):
    kill_while_stepping(runner, monkeypatch, "road", 0.8)
    from quartercar_analysis.recording_metrics import load_run
    # 0.1 s instead of the default 20 ms: a loaded test machine must not trip it before the kill.
    result = runner.run(Scenario(profile="sine", controller="pid", duration=2.0, mode="realtime",
                                 sets={"watchdog_timeout": 0.1}), str(tmp_path / "rt-noroad.mcap"))
    assert result.status == "finished"
    run = load_run(result.output)
    stale = [e for e in run.events if e["event"] == "road_stale"]
    assert stale and "holding" in stale[-1]["message"]
    k = stale[-1]["step"]
    road = run.trajectory.road_m
    assert road[k + 5] == road[-1]                   # held at its last value to the end
    assert run.trajectory.time_s.size == 2000


def test_a_pause_of_every_node_loses_neither_the_controller_nor_a_message(runner, tmp_path, monkeypatch):
    """SIGSTOP every node for 0.5 s (a stand-in for a VM pause), then SIGCONT.

    The plant did not run either, so the controller's silence must not count against it (tests/test_chaos.py
    stops one node at a time for up to 6.5 s)."""
    def pause(nodes):
        plant = next(n for n in nodes if n.spec.name == "plant")
        for node in nodes:          # the plant last: it takes what is in flight, and nothing waits for it after
            if node is not plant:
                node.process.send_signal(signal.SIGSTOP)
        time.sleep(0.005)
        plant.process.send_signal(signal.SIGSTOP)
        time.sleep(0.5)
        for node in nodes:
            node.process.send_signal(signal.SIGCONT)

    while_stepping(runner, monkeypatch, 0.8, pause)
    from quartercar_analysis.recording_metrics import load_run
    # 0.25 s instead of the default 20 ms, still half the pause: a loaded test machine (the other worker, the
    # recorder's catch-up over UDP after the pause) must not trip it outside the pause.
    result = runner.run(Scenario(profile="sine", controller="pid", duration=2.5, mode="realtime",
                                 sets={"watchdog_timeout": 0.25}), str(tmp_path / "rt-pause.mcap"))
    assert result.status == "finished"
    run = load_run(result.output)
    assert [e["event"] for e in run.events if e["event"] == "controller_lost"] == []
    assert run.trajectory.time_s.size == 2500       # every step recorded, the pause's too
    finished = next(e for e in run.events if e["event"] == "finished")
    assert finished["late_steps"] >= 300            # the plant really stood still for the pause


def _catches_sigterm(pid: int) -> bool:
    """SigCgt in /proc/PID/status is the mask of caught signals; SIGTERM is bit 15."""
    try:
        with open(f"/proc/{pid}/status") as status:
            mask = next(line.split()[1] for line in status if line.startswith("SigCgt:"))
    except (OSError, StopIteration):
        return False
    return bool(int(mask, 16) & (1 << (signal.SIGTERM - 1)))


SIGTERM_NODES = [
    ("quartercar_plant", "plant_node", []),                         # blocked waiting for peers
    ("road_profile", "road_node", []),
    ("quartercar_controller", "pid_controller", []),
    ("quartercar_controller", "passive_controller", []),
    # It would close its file and exit once the plant's SIGTERM ends the run: kept running for its own SIGTERM.
    ("quartercar_recording", "recorder_node", ["-p", "output:={tmp}/term.mcap", "-p", "stop_after_run:=false"]),
]


@pytest.fixture(scope="module")
def running_nodes(tmp_path_factory):
    """Every node of SIGTERM_NODES started at once, each past the point where it handles SIGTERM."""
    tmp = tmp_path_factory.mktemp("term")
    processes = [subprocess.Popen([node_executable(package, executable), "--ros-args",
                                   *[a.format(tmp=tmp) for a in args]],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                 for package, executable, args in SIGTERM_NODES]
    try:
        # The node's own process (as `ros2 run` execs it): once its SIGTERM handler is in, it must stop cleanly
        # (a fixed sleep is not enough on a loaded machine: start-up alone can take seconds).
        deadline = time.monotonic() + 60
        while (not all(_catches_sigterm(p.pid) or p.poll() is not None for p in processes)
               and time.monotonic() < deadline):
            time.sleep(0.1)
        time.sleep(1.0)  # and well into its loop
        yield processes
    finally:
        for p in processes:
            if p.poll() is None:
                p.kill()
                p.communicate()


@pytest.mark.parametrize("case", range(len(SIGTERM_NODES)), ids=lambda i: SIGTERM_NODES[i][1])
def test_sigterm_stops_every_node_cleanly(running_nodes, case):
    process = running_nodes[case]
    assert process.poll() is None, process.communicate()
    process.send_signal(signal.SIGTERM)
    out, err = process.communicate(timeout=10)
    assert process.returncode == 0, err
    assert "Traceback" not in err


def test_metrics_of_a_recording_cut_anywhere_use_the_steps_every_topic_has(tmp_path):
    """A crash cuts the file after any chunk, and a chunk can end between two messages of one step."""
    from quartercar_analysis.recording_metrics import recording_metrics
    from quartercar_recording.reader import read_recording
    from quartercar_recording.synthetic import write_synthetic_recording
    path = tmp_path / "full.mcap"
    write_synthetic_recording(str(path), 3000, chunk_size_bytes=16 * 1024)
    data = path.read_bytes()
    steps, uneven = [], 0
    for tenth in range(1, 10):
        cut = tmp_path / f"cut{tenth}.mcap"
        cut.write_bytes(data[: len(data) * tenth // 10])
        counts = read_recording(str(cut)).message_counts
        uneven += counts["/plant/joint_states"] != counts["/plant/road"]
        steps.append(recording_metrics(str(cut))["steps"])
    assert uneven > 0  # the case this is about: the state of a step is there, its road message is not
    assert steps == sorted(steps) and 0 < steps[0] and steps[-1] < 3000


def test_metrics_of_a_truncated_recording_uses_what_is_readable(tmp_path):
    import shutil

    from quartercar_recording.synthetic import write_synthetic_recording
    path = tmp_path / "full.mcap"
    write_synthetic_recording(str(path), 3000)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 2 // 3])
    result = main_captured("metrics", str(cut), "--json")  # the command's main(), in this process
    assert result.returncode == 0, result.stderr
    assert "warning" in result.stderr and "incomplete" in result.stderr.lower()
    import json
    assert 0 < json.loads(result.stdout)["steps"] < 3000
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    result = main_captured("metrics", str(empty))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    del shutil
