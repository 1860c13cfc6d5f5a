"""Recorder node end to end: subprocess recorder, publishers in this process."""
import json
import os
import signal
import subprocess
import sys
import time

import pytest
import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, String

from quartercar_recording.reader import read_recording

PKG_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                 history=HistoryPolicy.KEEP_LAST, depth=1000)
STATUS_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL,
                        history=HistoryPolicy.KEEP_LAST, depth=1)


@pytest.fixture(scope="module")
def node():
    rclpy.init(domain_id=int(os.environ["ROS_DOMAIN_ID"]))  # the module's (conftest.py)
    n = rclpy.create_node("recorder_test_publisher")
    yield n
    n.destroy_node()
    rclpy.try_shutdown()


def start_recorder(output, *params, node_name=None):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONPATH=PKG_DIR + os.pathsep + os.environ.get("PYTHONPATH", ""),
               PYTHONUNBUFFERED="1")
    args = [sys.executable, "-m", "quartercar_recording.recorder_node", "--ros-args",
            "-p", f"output:={output}",
            # Quoted: ROS parses parameter values as YAML.
            "-p", 'metadata_json:=\'{"run": {"scenario": "test", "seed": 7}}\'']
    for p in params:
        args += ["-p", p]
    if node_name:
        args += ["-r", f"__node:={node_name}"]
    return subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


class Status:
    def __init__(self, node):
        self.last = None
        self.sub = node.create_subscription(String, "/recorder/status", self.cb, STATUS_QOS)

    def cb(self, msg):
        self.last = json.loads(msg.data)


def terminate(proc):
    """SIGTERM (the recorder finalizes its file on it); returns its stdout and stderr."""
    proc.send_signal(signal.SIGTERM)
    return proc.communicate(timeout=15)


def spin_until(node, predicate, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
        if predicate():
            return True
    return False


def recorded(status, topic):
    return (status.last or {}).get("message_counts", {}).get(topic, 0)


def publish_until_recorded(node, status, publish, topics):
    """We may see the recorder's readers before they see us, and a volatile reader misses what came before:
    publish() is repeated until the recorder has recorded one on every topic; returns the counts by then."""
    deadline, published = time.monotonic() + 20, 0
    while not all(recorded(status, t) for t in topics) and time.monotonic() < deadline:
        publish()
        published += 1
        spin_until(node, lambda: all(recorded(status, t) for t in topics), 0.5)
    assert all(recorded(status, t) for t in topics), status.last
    # Every repeat in flight lands, and the status catches up: at once if none was lost before the match.
    spin_until(node, lambda: all(recorded(status, t) == published for t in topics), 1.5)
    return {t: recorded(status, t) for t in topics}


def wait_recorder_matched(node, status, output, *publishers):
    """Matching is per direction: once our writers see the recorder's readers, wait until the recorder's readers
    see each of our writers too (its status's publisher_counts), or what we send first can be lost."""
    def matched():
        counts = (status.last or {}).get("publisher_counts", {}) if (status.last or {}).get("output") == output else {}
        return all(counts.get(p.topic_name, 0) >= sum(q.topic_name == p.topic_name for q in node.publishers)
                   for p in publishers)
    assert spin_until(node, matched, 15), f"the recorder has not matched our writers: {status.last}"


def publish_run(node, status, output, n):
    js_pub = node.create_publisher(JointState, "/plant/joint_states", QOS)
    f_pub = node.create_publisher(Float64, "/actuator/force", QOS)
    assert spin_until(node, lambda: js_pub.get_subscription_count() > 0
                      and f_pub.get_subscription_count() > 0, 15), "recorder never subscribed"
    wait_recorder_matched(node, status, output, js_pub, f_pub)
    for k in range(n):
        m = JointState()
        m.header.stamp.sec, m.header.stamp.nanosec = k // 1000, (k % 1000) * 1_000_000
        m.name = ["body", "wheel"]
        m.position = [k * 1e-3, -k * 1e-3]
        m.velocity = [1.0, 2.0]
        m.effort = [float(k), -float(k)]
        js_pub.publish(m)
        f_pub.publish(Float64(data=k * 0.5))
        if k % 50 == 49:
            time.sleep(0.02)   # ~5k msg/s in total, well within the recorder's rate
    return js_pub, f_pub


def test_sigterm_finalizes_file_with_all_messages(node, tmp_path):
    out = str(tmp_path / "run" / "rec.mcap")
    proc = start_recorder(out)
    try:
        status = Status(node)
        n = 2000
        publish_run(node, status, out, n)
        ok = spin_until(node, lambda: status.last is not None and status.last["message_counts"].get(
            "/plant/joint_states") == n and status.last["message_counts"].get(
            "/actuator/force") == n, 20)
        assert ok, f"recorder status: {status.last}"
        assert status.last["output"] == out
        stdout, stderr = terminate(proc)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stderr
    assert "recorder: wrote 4000 messages" in stdout
    rec = read_recording(out)
    assert rec.complete, rec.warnings
    assert rec.message_counts["/plant/joint_states"] == n
    assert rec.message_counts["/actuator/force"] == n
    js = rec.topics["/plant/joint_states"]
    assert js["name"] == ["body", "wheel"]
    assert js["effort"][:, 0].tolist() == [float(k) for k in range(n)]
    assert rec.topics["/actuator/force"]["data"][-1] == (n - 1) * 0.5
    assert (js["publish_time_ns"] <= js["log_time_ns"]).all()
    assert rec.metadata["run"] == {"scenario": "test", "seed": "7"}
    assert "rosbag2" in rec.metadata


def test_sigkill_leaves_readable_file_up_to_last_chunk(node, tmp_path):
    out = str(tmp_path / "killed.mcap")
    proc = start_recorder(out, "max_chunk_duration_s:=0.3")
    try:
        status = Status(node)
        n = 1500
        publish_run(node, status, out, n)
        assert spin_until(node, lambda: status.last is not None and status.last[
            "message_counts"].get("/actuator/force") == n, 20), status.last
        spin_until(node, lambda: False, 1.0)   # > wall-time chunk bound
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    rec = read_recording(out)
    assert rec.complete is False
    # The last chunk was closed by the wall-time bound before the kill.
    assert rec.message_counts["/actuator/force"] == n
    assert rec.topics["/actuator/force"]["data"].tolist() == [k * 0.5 for k in range(n)]


def test_missing_output_parameter_fails_cleanly():
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONPATH=PKG_DIR + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, "-m", "quartercar_recording.recorder_node"],
                          env=env, capture_output=True, text=True, timeout=20)
    assert proc.returncode == 2
    assert "parameter 'output'" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_a_full_disk_is_exit_code_28_with_the_path(tmp_path):
    """ENOSPC's number: the exit code tells the runner, whose log of the recorder is on the full disk too."""
    from quartercar_recording.writer import DISK_FULL_EXIT_CODE
    output = tmp_path / "run.mcap"
    output.symlink_to("/dev/full")
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONPATH=PKG_DIR + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, "-m", "quartercar_recording.recorder_node", "--ros-args", "-p",
                           f"output:={output}"], env=env, capture_output=True, text=True, timeout=20)
    assert proc.returncode == DISK_FULL_EXIT_CODE == 28
    assert proc.stderr.strip() == f"recorder: error: no space left on {output}"


def test_on_sim_time_the_recorded_clock_is_the_only_clock_reader_and_sets_log_times(node, tmp_path):
    from rosgraph_msgs.msg import Clock
    out = str(tmp_path / "sim.mcap")
    # Its own name: a recorder SIGKILLed by an earlier test lingers in discovery with its /clock reader.
    proc = start_recorder(out, "use_sim_time:=true", node_name="sim_time_recorder")
    try:
        clock_pub = node.create_publisher(Clock, "/clock", QOS)
        js_pub = node.create_publisher(JointState, "/plant/joint_states", QOS)
        assert spin_until(node, lambda: clock_pub.get_subscription_count() > 0
                          and js_pub.get_subscription_count() > 0, 15), "recorder never subscribed"
        status = Status(node)
        wait_recorder_matched(node, status, out, clock_pub, js_pub)
        # One reader: rclpy's TimeSource reader of /clock is gone (each reader costs every publish).
        readers = lambda: [i.node_name for i in node.get_subscriptions_info_by_topic("/clock")
                           if i.node_name == "sim_time_recorder"]
        spin_until(node, lambda: readers() == ["sim_time_recorder"], 5)
        assert readers() == ["sim_time_recorder"]

        def step(k):
            tick = Clock()
            tick.clock.sec, tick.clock.nanosec = 0, k * 1_000_000
            clock_pub.publish(tick)
            state = JointState(name=["body", "wheel"], position=[0.0, 0.0])
            state.header.stamp = tick.clock
            js_pub.publish(state)

        warmup = publish_until_recorded(node, status, lambda: step(0), ["/clock", "/plant/joint_states"])
        n = 500
        for k in range(1, n + 1):
            step(k)
            if k % 50 == 0:
                time.sleep(0.02)
        assert spin_until(node, lambda: recorded(status, "/plant/joint_states") == warmup["/plant/joint_states"] + n
                          and recorded(status, "/clock") == warmup["/clock"] + n, 20), status.last
        _, stderr = terminate(proc)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stderr
    rec = read_recording(out)
    clock, js = rec.topics["/clock"], rec.topics["/plant/joint_states"]
    expected = [k * 1_000_000 for k in range(1, n + 1)]
    assert clock["log_time_ns"].tolist() == [0] * warmup["/clock"] + expected  # /clock is logged at its own time
    # A state is logged at the newest sim time the recorder had taken, in order. /clock is drained first, but a
    # clock and its state that arrive while the recorder drains the other topics are taken state first: that
    # state is logged a step (or a few) before its own stamp, never far from it.
    logs_ns, stamps_ns = js["log_time_ns"], (js["stamp_s"] * 1e9).round()
    assert set(logs_ns.tolist()) <= {0, *expected} and (logs_ns[1:] >= logs_ns[:-1]).all()
    assert (abs(logs_ns - stamps_ns) <= 50 * 1_000_000).all()


def test_a_clock_at_a_negative_time_is_recorded_not_a_crash(node, tmp_path):
    """A /clock with sec < 0 (a test tool's stop signal, say) once killed the recorder and its file."""
    from rosgraph_msgs.msg import Clock
    out = str(tmp_path / "negative.mcap")
    proc = start_recorder(out, "use_sim_time:=true", 'topics:=["/clock"]', node_name="negative_clock_recorder")
    try:
        clock_pub = node.create_publisher(Clock, "/clock", QOS)
        assert spin_until(node, lambda: clock_pub.get_subscription_count() > 0, 15), "recorder never subscribed"
        status = Status(node)
        wait_recorder_matched(node, status, out, clock_pub)

        def tick(sec, nanosec):
            message = Clock()
            message.clock.sec, message.clock.nanosec = sec, nanosec
            clock_pub.publish(message)

        before = publish_until_recorded(node, status, lambda: tick(0, 1_000_000), ["/clock"])["/clock"]
        tick(-1, 0)
        tick(0, 2_000_000)
        assert spin_until(node, lambda: recorded(status, "/clock") == before + 2, 20), status.last
        stdout, stderr = terminate(proc)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stderr
    assert "negative time" in stderr + stdout
    clock = read_recording(out).topics["/clock"]
    repeats = len(clock["clock_s"]) - 2
    assert clock["log_time_ns"].tolist() == [1_000_000] * (repeats + 1) + [2_000_000]  # the bad one: time before
    assert clock["clock_s"].tolist() == [0.001] * repeats + [-1.0, 0.002]
