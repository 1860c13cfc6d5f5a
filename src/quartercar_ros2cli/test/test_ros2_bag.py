"""The player and recorder through their command lines, `ros2 bag info|play|record` and `quartercar play`
(which runs the same player), driven as a user would.

Commands that play (the player replaces the command's process) or record run
as subprocesses from PATH (source /tmp/env.sh first), `ros2 bag info` and
`ros2 param set` in this process (ros2_in_process: ros2's main); an rclpy node
in this test process, in its own context, subscribes or publishes. All use one
ROS_DOMAIN_ID chosen for this module, with discovery limited to localhost; the
processes are stopped in finally blocks.

The player is started with --wait-for-subscribers 1 so that it publishes only
once this process's subscriber is matched: DDS discovery here takes from 0.2
to ~3.5 s, and without the wait the first messages would race it.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import time

import pytest
from ros2_in_process import in_process, ros2_in_process

from quartercar_cli.main import main as quartercar_main
from quartercar_ros2cli.main import main as ros2_main

pytestmark = pytest.mark.skipif(shutil.which("ros2") is None, reason="ros2 not on PATH: source /tmp/env.sh")


def env() -> dict:
    """The commands' environment: the module's leased domain (conftest.py), localhost discovery."""
    return {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "PYTHONUNBUFFERED": "1"}


STEPS = 1000  # 1 s at 1 kHz
QUARTERCAR_PLAY = ("quartercar", "play")


def _clean(stderr: str) -> str:
    """stderr without Fast DDS's shared-memory transport warnings (environment noise)."""
    return "\n".join(line for line in stderr.splitlines() if "RTPS_TRANSPORT_SHM" not in line)


def run(*argv: str, timeout: float = 30.0) -> subprocess.CompletedProcess:
    result = subprocess.run(list(argv), env=env(), capture_output=True, text=True, timeout=timeout)
    result.stderr = _clean(result.stderr)
    assert "Traceback" not in result.stderr, result.stderr
    return result


def refused_here(monkeypatch, *argv: str) -> subprocess.CompletedProcess:
    """A play command (`ros2 bag play ...`, `quartercar play ...`) whose own argument parser refuses it, in this
    process. Had it accepted them it would exec the player in place of this process: that fails the test instead."""
    def player(path, _argv):
        raise AssertionError(f"{argv} was accepted: the command started {path}")

    monkeypatch.setattr(os, "execv", player)
    result = in_process({"ros2": ros2_main, "quartercar": quartercar_main}[argv[0]], *argv)
    assert "Traceback" not in result.stderr, result.stderr
    return result


def ros2_here(*args: str) -> subprocess.CompletedProcess:
    """`ros2 *args` in this process, for a command that ends by itself and does not become the player (play execs
    it: that stays a subprocess)."""
    result = ros2_in_process(*args)
    result.stderr = _clean(result.stderr)
    assert "Traceback" not in result.stderr, result.stderr
    return result


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    from quartercar_recording import synthetic
    path = str(tmp_path_factory.mktemp("bag") / "run.mcap")
    synthetic.write_synthetic_recording(path, STEPS)
    return path


class Ros:
    """An rclpy node in its own context on this module's domain."""

    def __init__(self):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self.context = rclpy.Context()
        rclpy.init(args=[], context=self.context, domain_id=int(os.environ["ROS_DOMAIN_ID"]))
        self.node = rclpy.create_node(f"_test_bag_{os.getpid()}", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.taken = 0  # messages received by the subscriptions made with subscribe()

    def subscribe(self, msg_type, topic: str, qos=None) -> list:
        from quartercar_common import contract
        received: list = []

        def on_message(message) -> None:
            received.append((time.monotonic(), message))
            self.taken += 1
        self.node.create_subscription(msg_type, topic, on_message, qos or contract.loop_qos())
        return received

    def spin_until_quiet(self, quiet_s: float, timeout: float) -> None:
        """Spin until no message came for quiet_s (at most timeout)."""
        end = time.monotonic() + timeout
        last = time.monotonic()
        while time.monotonic() - last < quiet_s and time.monotonic() < end:
            before = self.taken
            self.executor.spin_once(timeout_sec=0.02)
            if self.taken != before:
                last = time.monotonic()

    def spin_until(self, done, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while not done() and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)
        return done()

    def close(self) -> None:
        import rclpy
        self.executor.shutdown(timeout_sec=0.5)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def ros():
    handle = Ros()
    try:
        yield handle
    finally:
        handle.close()


def start(*argv: str) -> subprocess.Popen:
    return subprocess.Popen(list(argv), env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def finish(process: subprocess.Popen, ros: Ros, timeout: float = 20.0) -> tuple[int, str, str]:
    """Spin while *process* runs (it publishes to us), then collect its output."""
    try:
        ros.spin_until(lambda: process.poll() is not None, timeout)
        # Then take what this process has not taken yet: at rate 10 the player publishes faster than a
        # Python executor takes (the samples wait in our reader's history), so spin until it is quiet.
        ros.spin_until_quiet(0.3, timeout)
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=5)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    err = _clean(err)
    assert "Traceback" not in err, err
    return process.returncode, out, err


# ---------------------------------------------------------------------------
def test_info_prints_rosbag2_layout_with_counts_and_types(recording):
    from quartercar_recording.reader import read_recording
    result = ros2_here("bag", "info", recording)
    assert result.returncode == 0, result.stderr
    out = result.stdout
    for label in ("Files:", "Bag size:", "Storage id:        mcap", "ROS Distro:", "Duration:",
                  "Start:", "End:", "Messages:", "Topic information:"):
        assert re.search(rf"^{re.escape(label)}", out, re.M), (label, out)
    rec = read_recording(recording)
    assert re.search(rf"^Messages:\s+{rec.total_messages}$", out, re.M)
    assert re.search(r"^Duration:\s+0\.999000000s$", out, re.M)
    topics = re.findall(r"Topic: (\S+) \| Type: (\S+) \| Count: (\d+) \| Serialization Format: cdr",
                        out)
    assert {t: (ty, int(n)) for t, ty, n in topics} == {
        t: (rec.types[t], rec.message_counts[t]) for t in rec.types}
    assert [t for t, _, _ in topics] == sorted(rec.types)   # --sort name (the default)


def test_info_of_unfinished_and_bad_files(tmp_path):
    from quartercar_recording import synthetic
    killed = str(tmp_path / "killed.mcap")
    synthetic.write_synthetic_recording(killed, 3000, chunk_size_bytes=32 * 1024, close=False)
    result = ros2_here("bag", "info", killed)
    assert result.returncode == 0
    assert re.search(r"^Messages:\s+\d+$", result.stdout, re.M)
    assert "WARNING" in result.stderr and "incomplete" in result.stderr
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not a bag at all" * 100)
    for path in (str(junk), str(tmp_path / "missing.mcap")):
        result = ros2_here("bag", "info", path)
        assert result.returncode != 0 and result.stdout == ""
        assert len(result.stderr.strip().splitlines()) == 1, result.stderr

def test_ros2_bag_play_remap(recording, ros):
    from sensor_msgs.msg import Imu

    from quartercar_common import contract
    remapped = ros.subscribe(Imu, "/replayed/imu")
    original = ros.subscribe(Imu, "/plant/imu")
    process = start("ros2", "bag", "play", recording, "--rate", "10", "--topics", "/plant/imu",
                    "--remap", "/plant/imu:=/replayed/imu", "--wait-for-subscribers", "1")
    code, out, err = finish(process, ros)
    assert code == 0, err
    assert original == []
    assert [contract.stamp_to_ns(m.header.stamp) for _, m in remapped] == [k * 1_000_000 for k in range(STEPS)]
    assert remapped[-1][1].header.frame_id == "body"


def test_ros2_bag_record_then_sigint_gives_a_complete_bag(tmp_path, ros):
    from std_msgs.msg import Float64, String

    from quartercar_common import contract
    from quartercar_recording.reader import read_recording
    output = str(tmp_path / "bag")
    status = ros.subscribe(String, "/recorder/status", qos=contract.latched_qos())
    publisher = ros.node.create_publisher(Float64, "/actuator/force", contract.loop_qos())
    process = start("ros2", "bag", "record", "-o", output, "/actuator/force")
    try:
        assert ros.spin_until(lambda: publisher.get_subscription_count() > 0, 15), "no recorder"
        for k in range(50):
            publisher.publish(Float64(data=float(k)))

        def recorded() -> int:
            if not status:
                return 0
            return json.loads(status[-1][1].data)["message_counts"].get("/actuator/force", 0)
        assert ros.spin_until(lambda: recorded() >= 50, 10), status[-1:] if status else "no status"
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=10)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 0, err
    assert "Traceback" not in err
    bag_file = os.path.join(output, "bag_0.mcap")
    rec = read_recording(bag_file)
    assert rec.complete and rec.warnings == []
    assert rec.message_counts == {"/actuator/force": 50}
    assert rec.topics["/actuator/force"]["data"].tolist() == [float(k) for k in range(50)]
    assert os.path.isfile(os.path.join(output, "metadata.yaml"))
    info = ros2_here("bag", "info", output)
    assert info.returncode == 0
    assert "Topic: /actuator/force | Type: std_msgs/msg/Float64 | Count: 50" in info.stdout


# ---------------------------------------------------------------------------
def test_ros2_bag_record_records_latched_topics_published_before_it_started(tmp_path, ros):
    """rosbag2 requests transient_local of a topic whose publishers all offer it: the messages they latched
    before the recording started are in the bag (/robot_description and /plant/events as a run publishes
    them, with contract.latched_qos()); a volatile topic next to them is still recorded live."""
    from std_msgs.msg import Float64, String

    from quartercar_common import contract
    from quartercar_recording.reader import read_recording
    output = str(tmp_path / "latched.mcap")
    urdf = '<robot name="quarter_car"/>'
    description = ros.node.create_publisher(String, contract.ROBOT_DESCRIPTION, contract.latched_qos())
    events = ros.node.create_publisher(String, contract.PLANT_EVENTS, contract.latched_qos())
    force = ros.node.create_publisher(Float64, contract.ACTUATOR_FORCE, contract.loop_qos())
    description.publish(String(data=urdf))
    for k in range(3):
        events.publish(String(data=json.dumps({"event": "started" if k == 0 else "step", "k": k})))
    status = ros.subscribe(String, "/recorder/status", qos=contract.latched_qos())
    process = start("ros2", "bag", "record", "-o", output, contract.ROBOT_DESCRIPTION, contract.PLANT_EVENTS,
                    contract.ACTUATOR_FORCE)
    try:
        assert ros.spin_until(lambda: force.get_subscription_count() > 0, 30), "no recorder"
        force.publish(Float64(data=1.5))

        def counts() -> dict:
            return json.loads(status[-1][1].data)["message_counts"] if status else {}
        wanted = {contract.ROBOT_DESCRIPTION: 1, contract.PLANT_EVENTS: 3, contract.ACTUATOR_FORCE: 1}
        assert ros.spin_until(lambda: all(counts().get(t, 0) >= n for t, n in wanted.items()), 15), counts()
    finally:
        process.send_signal(signal.SIGINT)  # passed on to the recorder, which would outlive a SIGKILL of ros2
        try:
            _out, err = process.communicate(timeout=10)
        finally:
            if process.poll() is None:
                process.kill()
                process.communicate()
    assert process.returncode == 0, err
    rec = read_recording(output)
    assert rec.message_counts == wanted
    assert list(rec.topics[contract.ROBOT_DESCRIPTION]["data"]) == [urdf]
    assert [json.loads(e)["k"] for e in rec.topics[contract.PLANT_EVENTS]["data"]] == [0, 1, 2]


def test_quartercar_play_publishes_the_recorded_messages_at_rate(recording, ros):
    from sensor_msgs.msg import Imu, JointState

    from quartercar_common import contract
    states = ros.subscribe(JointState, "/plant/joint_states")
    imu = ros.subscribe(Imu, "/plant/imu")
    process = start(*QUARTERCAR_PLAY, recording, "--rate", "5", "--topics", "/plant/joint_states",
                    "--wait-for-subscribers", "1")
    code, out, err = finish(process, ros)
    assert code == 0, err
    assert len(states) == STEPS and imu == []
    assert [contract.stamp_to_ns(m.header.stamp) for _, m in states] == \
        [k * 1_000_000 for k in range(STEPS)]
    assert list(states[10][1].name) == ["body", "wheel"]
    summary = [line for line in out.splitlines() if line.startswith("player:")]
    assert len(summary) == 1 and f"published {STEPS} messages" in summary[0]
    assert f"/plant/joint_states={STEPS}" in summary[0]
    # 0.999 s of log time at rate 5 are due over 0.1998 s: never early, as the schedule is a lower bound (a loaded
    # machine only makes it later, so there is no upper bound here: timing is no test).
    wall = float(re.search(r"in ([0-9.]+) s", summary[0]).group(1))
    assert wall >= 0.999 / 5 - 5e-4, summary[0]   # printed to the ms


def test_bad_play_input_is_one_line_and_exit_2(recording, tmp_path, monkeypatch):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(os.urandom(512))
    # The player refuses the files and the remap (a process: the command execs it); the command's own parser the
    # rate and the delay (in this process).
    for argv in ([str(tmp_path / "missing.mcap")], [str(junk)],
                 [recording, "--remap", "/plant/imu"], [recording, "--rate", "0"], [recording, "--delay", "-1"]):
        parsed = {"--rate", "--delay"} & set(argv)
        result = refused_here(monkeypatch, *QUARTERCAR_PLAY, *argv) if parsed else run(*QUARTERCAR_PLAY, *argv)
        assert result.returncode == 2, (argv, result)
        lines = [line for line in result.stderr.splitlines() if line.strip()]
        assert lines and ("error" in lines[-1]), (argv, result.stderr)
        if not {"--rate", "--delay"} & set(argv):  # argparse prints its usage too
            assert len(lines) == 1, (argv, result.stderr)




# ---------------------------------------------------------------------------
# ros2bag play's (Jazzy) options and defaults
def _message_classes(types: dict) -> dict:
    import importlib
    return {topic: getattr(importlib.import_module(".".join(name.split("/")[:2]).replace("/", ".")),
                           name.split("/")[2]) for topic, name in types.items()}


def test_ros2_bag_play_replays_the_recorded_clock_like_any_topic(recording, ros):
    """rosbag2 plays every recorded topic, /clock too (quartercar play leaves it out: the plant owns /clock)."""
    from quartercar_common import contract
    from quartercar_recording.reader import read_recording
    rec = read_recording(recording)
    received = {topic: ros.subscribe(cls, topic) for topic, cls in _message_classes(rec.types).items()}
    code, _out, err = finish(start("ros2", "bag", "play", recording, "--rate", "10", "--wait-for-subscribers", "1"),
                             ros)
    assert code == 0, err
    clocks = [contract.stamp_to_ns(m.clock) for _, m in received["/clock"]]
    assert clocks == [round(s * 1e9) for s in rec.topics["/clock"]["clock_s"]]   # the recorded samples
    assert {topic: len(messages) for topic, messages in received.items()} == rec.message_counts


def test_bare_clock_publishes_the_playback_time_at_40_hz(recording, ros):
    """A bare --clock is rosbag2's 40 Hz of the player's playback time, not one Clock per recorded message: over
    the recording's 1 s at rate 1, ~40 Clocks (a per-message clock would send 1000), rising, within the
    recording's span; the recorded /clock is excluded meanwhile."""
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu

    from quartercar_common import contract
    clocks = ros.subscribe(Clock, "/clock")
    imu = ros.subscribe(Imu, "/plant/imu")
    code, _out, err = finish(start("ros2", "bag", "play", recording, "--clock", "--topics", "/plant/imu", "/clock",
                                   "--wait-for-subscribers", "1"), ros)
    assert code == 0, err
    assert len(imu) == STEPS
    times = [contract.stamp_to_ns(m.clock) for _, m in clocks]
    assert 10 <= len(times) <= 100, len(times)            # 40 Hz over ~1 s (a loaded machine: fewer)
    assert times == sorted(times) and 0 <= times[0] and times[-1] <= (STEPS - 1) * 1_000_000
    assert len(set(times)) >= len(times) - 2               # the playback time, not the recorded samples


def test_play_flags_are_ros2bags(recording, monkeypatch):
    """ros2bag's own positive_float refuses 0 for --delay and --clock (argparse's 'invalid positive_float value',
    exit 2); --clock-topics-all and --clock are mutually exclusive. The command's parser refuses them: in this
    process."""
    for argv, message in ((["-d", "0"], "argument -d/--delay: invalid positive_float value: '0'"),
                          (["--clock", "0"], "argument --clock: invalid positive_float value: '0'"),
                          (["--start-offset", "-1"], "argument --start-offset: Value -1 is less than zero."),
                          (["--clock", "--clock-topics-all"], "not allowed with argument")):
        result = refused_here(monkeypatch, "ros2", "bag", "play", recording, *argv)
        assert result.returncode == 2 and message in result.stderr, (argv, result.stderr)


def test_start_offset_and_playback_duration_bound_what_is_played(recording, ros):
    """--start-offset 0.5 --playback-duration 0.2: the messages logged from 0.5 s to 0.7 s after the start
    (rosbag2: playback stops at the first message after start + offset + duration)."""
    from sensor_msgs.msg import Imu

    from quartercar_common import contract
    imu = ros.subscribe(Imu, "/plant/imu")
    code, _out, err = finish(start("ros2", "bag", "play", recording, "-r", "10", "--topics", "/plant/imu",
                                   "--start-offset", "0.5", "--playback-duration", "0.2",
                                   "--wait-for-subscribers", "1"), ros)
    assert code == 0, err
    assert [contract.stamp_to_ns(m.header.stamp) for _, m in imu] == [k * 1_000_000 for k in range(500, 701)]


def test_recorded_qos_start_paused_and_resume(tmp_path, ros):
    """The publishers offer each topic's recorded offered_qos_profiles (a best-effort, transient-local topic
    here), an overrides file wins for its topic; --start-paused publishes nothing until `paused` is set false."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64

    from quartercar_recording import synthetic
    from quartercar_recording.writer import Ros2McapWriter, qos_profiles_yaml
    path = str(tmp_path / "qos.mcap")
    writer = Ros2McapWriter(path)
    sensor = writer.add_topic("/sensor", "std_msgs/msg/Float64",
                              qos_profiles_yaml("best_effort", "transient_local", "keep_last", 1))
    other = writer.add_topic("/other", "std_msgs/msg/Float64", qos_profiles_yaml("reliable", "volatile"))
    for k in range(20):
        writer.write(sensor, k * 1_000_000, k * 1_000_000, synthetic.encode_float64(float(k)))
        writer.write(other, k * 1_000_000, k * 1_000_000, synthetic.encode_float64(-float(k)))
    writer.close()
    overrides = tmp_path / "overrides.yaml"
    overrides.write_text("/other:\n  reliability: best_effort\n  durability: transient_local\n  depth: 3\n")
    received = ros.subscribe(Float64, "/sensor", qos=QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT,
                                                                durability=DurabilityPolicy.VOLATILE))
    process = start("ros2", "bag", "play", path, "--start-paused", "--qos-profile-overrides-path", str(overrides))
    try:
        def publisher(topic):
            found = ros.node.get_publishers_info_by_topic(topic)
            return found[0].qos_profile if found else None
        assert ros.spin_until(lambda: publisher("/sensor") and publisher("/other"), 15), "no player"
        for topic in ("/sensor", "/other"):
            qos = publisher(topic)
            assert (qos.reliability, qos.durability) == (ReliabilityPolicy.BEST_EFFORT,
                                                         DurabilityPolicy.TRANSIENT_LOCAL), topic
        assert ros.spin_until(lambda: "rosbag2_player" in ros.node.get_node_names(), 10)   # rosbag2's node name
        ros.spin_until(lambda: False, 0.5)
        assert received == [] and process.poll() is None                  # paused
        resume = ros2_here("param", "set", "/rosbag2_player", "paused", "false")
        assert (resume.returncode, resume.stdout) == (0, "Set parameter successful\n"), resume
        code, out, err = finish(process, ros)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert code == 0, err
    assert [m.data for _, m in received] == [float(k) for k in range(20)][-len(received):] and received
    assert "published 40 messages" in out


def test_bad_qos_overrides_is_ros2bags_error_line(recording, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("/plant/imu:\n  reliability: reliable\n  speed: 3\n")
    result = run("ros2", "bag", "play", recording, "--qos-profile-overrides-path", str(bad))
    assert (result.returncode, result.stderr.strip()) == (1, "[ERROR] [ros2bag]: Unexpected key `speed` for QoS "
                                                             "profile.")
