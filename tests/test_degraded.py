"""A run whose controller fell back or whose road froze either recovers or fails loudly, as `quartercar simulate`
runs it: a controller stopped and continued is taken back, a dead node ends with metrics and exit code 3 and one
line saying what happened and when, and --allow-degraded accepts such a run knowingly."""
import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest

from quartercar_common import contract

STARTED_LIMIT_S = 90.0


REALTIME = ["--mode", "realtime"]


def descendants(pid: int) -> list[int]:
    out = []
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as stream:
            children = [int(c) for c in stream.read().split()]
    except OSError:
        return out
    for child in children:
        out += [child, *descendants(child)]
    return out


def node_pid(root: int, node: str) -> int:
    for pid in descendants(root):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as stream:
                arguments = stream.read().split(b"\0")
        except OSError:
            continue
        if f"__node:={node}".encode() in arguments:
            return pid
    raise AssertionError(f"no process of node {node} under {root}")


@pytest.fixture(scope="module")
def events_listener():
    """A node on the module's domain that hears /plant/events, as any observer of a run does."""
    import rclpy
    from std_msgs.msg import String

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("degraded_test", context=context)
    heard = []
    node.create_subscription(String, contract.PLANT_EVENTS, lambda m: heard.append(json.loads(m.data)),
                             contract.latched_qos())
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    yield heard, executor
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def simulate_and_act(listener, tmp_path, args, node: str, after_s: float, action) -> dict:
    """Run `quartercar simulate ARGS --json`; after_s after the plant's `started` event, action(pid of node).
    Returns its exit code, stdout, stderr, the seconds from the action to its exit and the recording."""
    heard, executor = listener
    earlier = {e.get("run_id") for e in heard}  # an earlier run's events may still be on their way
    output = str(tmp_path / "run.mcap")
    process = subprocess.Popen(["quartercar", "simulate", *args, "--output", output, "--json"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + STARTED_LIMIT_S
        while not any(e["event"] == "started" and e.get("run_id") not in earlier for e in heard):
            assert process.poll() is None, process.communicate()
            assert time.monotonic() < deadline, "the plant never started"
            executor.spin_once(timeout_sec=0.05)
        time.sleep(after_s)
        action(node_pid(process.pid, node))
        acted = time.monotonic()
        stdout, stderr = process.communicate(timeout=300)
        return {"code": process.returncode, "stdout": stdout, "stderr": stderr, "after_s": time.monotonic() - acted,
                "exited_at": time.time(), "output": output}
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()


def errors(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.startswith("quartercar: error")]


def stop_for(seconds: float):
    def action(pid: int) -> None:
        os.kill(pid, signal.SIGSTOP)
        time.sleep(seconds)
        os.kill(pid, signal.SIGCONT)
    return action


def test_in_realtime_a_controller_stopped_and_continued_is_taken_back_and_the_run_fails_loudly(realtime_slot,
                                                                                             events_listener,
                                                                                             tmp_path):
    """SIGSTOP of the controller for 1.5 s: lost, then taken back once it answers again; 1.5 s of 4.5 s at 0 N is
    beyond max_fallback_pct (1 %): exit 3 with one line, and the metrics count the span."""
    from quartercar_analysis.recording_metrics import load_run

    run = simulate_and_act(events_listener, tmp_path, [*REALTIME, "--profile", "sine", "--controller",
                                                       "pid", "--duration", "4.5"], "pid_controller", 1.0,
                           stop_for(1.5))
    assert run["code"] == 3, run["stderr"]
    line, = errors(run["stderr"])
    assert line.startswith("quartercar: error: degraded run: controller pid_controller fell back to 0 N for ")
    assert "> max_fallback_pct=1 %" in line and " from t=" in line and "--allow-degraded" in line
    metrics = json.loads(run["stdout"])
    assert metrics["status"] == "degraded" and metrics["fallback_spans"] >= 1
    assert 1.4 <= metrics["fallback_time_s"] < 4.5          # the stop, and the time to catch up
    recording = load_run(run["output"])
    spans = [e for e in recording.events if e["event"] == "fallback"]
    assert len(spans) == metrics["fallback_spans"]
    back = [e for e in spans if e["ended"].startswith("taken back")]
    assert back, spans                                      # the controller drives again ...
    force = recording.trajectory.force_n
    after = force[back[-1]["step"] + 1:]
    assert after.size > 500 and np.sqrt(np.mean(after ** 2)) > 1.0   # ... with its own force, not 0 N
    longest = max(spans, key=lambda e: e["duration_s"])
    assert np.all(force[longest["start_step"]:longest["step"]] == 0.0)


@pytest.mark.parametrize("allow", [False, True])
def test_in_realtime_a_dead_road_fails_the_run_unless_allowed(realtime_slot, events_listener, tmp_path, allow):
    """SIGKILL of the road 1 s into 3 s: the road is held at its last height for the rest: degraded."""
    run = simulate_and_act(events_listener, tmp_path, [*REALTIME, "--profile", "sine", "--duration", "3",
                                                       *(["--allow-degraded"] if allow else [])], "road", 1.0,
                           lambda pid: os.kill(pid, signal.SIGKILL))
    from quartercar_analysis.recording_metrics import load_run

    metrics = json.loads(run["stdout"])
    # At normal scheduling a late road answer can also make a span of a few ms (counted too): the kill's is the
    # last, from after 1 s to the end.
    assert metrics["status"] == "degraded" and metrics["road_stale_spans"] >= 1
    road = [e for e in load_run(run["output"]).events if e["event"] in ("road_stale", "road_back")]
    assert road[-1]["event"] == "road_stale" and 1000 <= road[-1]["step"] < 2000, road
    killed_s = (metrics["steps"] - road[-1]["step"]) * 1e-3  # from the kill's span to the end
    assert metrics["steps"] == 3000 and 1.0 < killed_s <= metrics["road_stale_time_s"] < killed_s + 1.0
    assert "the road was frozen at its last height for " in metrics["message"]
    # (On a loaded machine the controller may miss its watchdog too: the line then names both.)
    if allow:
        assert run["code"] == 0 and errors(run["stderr"]) == []
        warning, = [line for line in run["stderr"].splitlines() if line.startswith("quartercar: warning: degraded")]
        assert "the road was frozen at its last height for " in warning
    else:
        assert run["code"] == 3
        line, = errors(run["stderr"])
        assert line.startswith("quartercar: error: degraded run: ")
        assert "the road was frozen at its last height for " in line
        assert "> max_road_stale_pct=1 %" in line and line.endswith("--allow-degraded accepts such a run")


def test_in_lockstep_a_dead_controller_ends_with_metrics_and_exit_3_at_once(events_listener, tmp_path):
    """SIGKILL of the controller: the plant falls back at once, records every step, and simulate prints the
    metrics and exits 3 without waiting for answers that will never come."""
    run = simulate_and_act(events_listener, tmp_path, ["--profile", "sine", "--controller", "pid", "--duration", "1.0"],
                           "pid_controller", 0.3, lambda pid: os.kill(pid, signal.SIGKILL))
    assert run["code"] == 3, run["stderr"]
    line, = errors(run["stderr"])
    assert line.startswith("quartercar: error: degraded run: controller pid_controller fell back to 0 N for ")
    metrics = json.loads(run["stdout"])
    assert metrics["steps"] == 1000 and metrics["fallback_spans"] == 1
    assert metrics["recorded_fraction"][contract.PLANT_JOINT_STATES] == 1.0   # every step recorded
    assert metrics["controller_timeouts"] == 0              # the exit was announced, no answer_timeout
    assert 0.0 < metrics["fallback_time_s"] < 1.0
    # From the plant's end of run (its log's time stamp) to simulate's exit: not the 30 s wait for answers that
    # never come (how long the steps take depends on the machine's load).
    with open(os.path.splitext(run["output"])[0] + ".logs/plant.log") as log:
        finished = next(line for line in log if "[plant]: finished: " in line)
    assert run["exited_at"] - float(finished.split("[")[2].split("]")[0]) < 20.0
