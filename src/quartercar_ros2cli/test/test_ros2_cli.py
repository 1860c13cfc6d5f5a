"""The `ros2` subset (node / topic / param verbs), driven as a user would.

The commands run against a real pid_controller started with `ros2 run`: those
started in the background as subprocesses (`ros2 ...` from PATH, after sourcing
the overlay), the others in this process (ros2_in_process: the same main, each
command with its own context and node). All share one ROS_DOMAIN_ID chosen for
this module, with discovery limited to localhost; the processes are stopped in
the fixtures' finally blocks.

DDS discovery here occasionally takes up to ~3.5 s, longer than the list
verbs wait (1-3 s): the list checks retry the command (like a user would
retype it) rather than assert on a single discovery.
"""
from __future__ import annotations

import os
import re
import select
import shutil
import signal
import subprocess
import time

import pytest
from ros2_in_process import ros2_in_process

pytestmark = pytest.mark.skipif(shutil.which("ros2") is None,
                                reason="ros2 not on PATH: source /tmp/env.sh (venv + ros2_ws/install)")


def env() -> dict:
    """The commands' environment: the module's leased domain (conftest.py), localhost discovery."""
    return {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "PYTHONUNBUFFERED": "1"}


def _clean(stderr: str) -> str:
    """stderr without Fast DDS's shared-memory transport warnings (environment noise)."""
    return "\n".join(line for line in stderr.splitlines() if "RTPS_TRANSPORT_SHM" not in line)


def ros2(*args: str) -> subprocess.CompletedProcess:
    result = ros2_in_process(*args)
    result.stderr = _clean(result.stderr)
    assert "Traceback" not in result.stderr, result.stderr
    return result


def ros2_until(predicate, *args: str, attempts: int = 5) -> subprocess.CompletedProcess:
    for _ in range(attempts):
        result = ros2(*args)
        if predicate(result):
            return result
    return result


class Processes:
    """Background processes of one test or module; all stopped by stop_all()."""

    def __init__(self):
        self.started: list[subprocess.Popen] = []

    def start(self, *args: str) -> subprocess.Popen:
        process = subprocess.Popen(["ros2", *args], env=env(), stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE, text=True)
        self.started.append(process)
        return process

    @staticmethod
    def interrupt(process: subprocess.Popen, timeout: float = 5.0) -> tuple[int, str, str]:
        """Ctrl-C, as a user would; returns (returncode, stdout, stderr)."""
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
        try:
            out, err = process.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            process.kill()
            out, err = process.communicate()
            pytest.fail(f"{process.args} did not stop on SIGINT")
        return process.returncode, out, _clean(err)

    def stop_all(self) -> None:
        for process in self.started:
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
        deadline = time.monotonic() + 5.0
        for process in self.started:
            try:
                process.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
            for stream in (process.stdout, process.stderr):
                if stream:
                    stream.close()


@pytest.fixture(scope="module")
def controller():
    processes = Processes()
    try:
        node = processes.start("run", "quartercar_controller", "pid_controller")
        # ready once its parameter services answer (this waits for discovery)
        result = ros2("param", "get", "/pid_controller", "kp", "--timeout", "10")
        assert result.returncode == 0, (result.stdout, result.stderr, node.poll())
        yield node
    finally:
        processes.stop_all()


@pytest.fixture
def processes():
    started = Processes()
    try:
        yield started
    finally:
        started.stop_all()


# --------------------------------------------------------------------------
# node / topic list
# --------------------------------------------------------------------------
def test_node_list_shows_the_controller_sorted_and_fully_qualified(controller, processes):
    count = processes.start("node", "list", "--count-nodes")  # meanwhile
    result = ros2_until(lambda r: "/pid_controller" in r.stdout.split(), "node", "list")
    assert result.returncode == 0, result.stderr
    names = result.stdout.split()
    assert "/pid_controller" in names
    assert names == sorted(names)
    assert all(name.startswith("/") and "/_" not in name for name in names)  # own hidden node not listed

    out, err = count.communicate(timeout=20)
    assert count.returncode == 0, err
    assert re.fullmatch(r"\d+\n", out), out


def test_topic_list_with_types(controller, processes):
    plain = processes.start("topic", "list")  # meanwhile
    result = ros2_until(lambda r: "/actuator/force [std_msgs/msg/Float64]" in r.stdout.splitlines(),
                        "topic", "list", "-t")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert "/actuator/force [std_msgs/msg/Float64]" in lines
    assert "/actuator/force_stamped [sensor_msgs/msg/JointState]" in lines
    assert "/plant/joint_states [sensor_msgs/msg/JointState]" in lines
    assert lines == sorted(lines)

    out, err = plain.communicate(timeout=20)
    assert plain.returncode == 0, err
    assert "/rosout" in out.split()
    assert "[" not in out


# --------------------------------------------------------------------------
# pub / echo
# --------------------------------------------------------------------------
STATE = "{name: [body, wheel], position: [0.01, 0.0], velocity: [0.0, 0.0]}"


def test_echo_once_prints_joint_state_and_the_controllers_answer(controller, processes):
    publisher = processes.start("topic", "pub", "/plant/joint_states", "sensor_msgs/msg/JointState",
                                STATE, "-r", "20")

    state = ros2("topic", "echo", "/plant/joint_states", "sensor_msgs/msg/JointState", "--once")
    assert state.returncode == 0, state.stderr
    assert state.stdout.endswith("---\n")
    assert "name:\n- body\n- wheel\nposition:\n- 0.01\n- 0.0\n" in state.stdout
    assert "header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: ''\n" in state.stdout
    assert state.stdout.count("---") == 1  # --once

    # the type is looked up in the graph when not given
    force = ros2("topic", "echo", "/actuator/force", "--once")
    assert force.returncode == 0, force.stderr
    assert re.fullmatch(r"data: -?\d+\.\d+(e[-+]\d+)?\n---\n", force.stdout), force.stdout

    csv = ros2("topic", "echo", "/plant/joint_states", "--once", "--csv")
    assert csv.stdout.splitlines()[0].endswith(",body,wheel,0.01,0.0,0.0,0.0,")

    rc, out, err = Processes.interrupt(publisher)
    assert "Traceback" not in err, err
    assert out.startswith("publisher: beginning loop\n")
    assert "publishing #1: sensor_msgs.msg.JointState(" in out


def test_pub_once_waits_for_a_subscriber_and_fills_the_message(controller, processes):
    echo = processes.start("topic", "echo", "/cli_test/force", "std_msgs/msg/Float64", "--once")
    result = ros2("topic", "pub", "/cli_test/force", "std_msgs/msg/Float64", "{data: 100.0}", "--once")
    assert result.returncode == 0, result.stderr
    assert "publisher: beginning loop\npublishing #1: std_msgs.msg.Float64(data=100.0)\n" in result.stdout
    # Discovery is asymmetric: pub can see echo's subscription before echo has matched pub, and a
    # volatile sample sent in that window is lost (ros2cli has the same race). Publish again until it lands.
    for _ in range(5):
        try:
            echo.wait(timeout=3)
            break
        except subprocess.TimeoutExpired:
            ros2("topic", "pub", "/cli_test/force", "std_msgs/msg/Float64", "{data: 100.0}", "--once")
    out, err = echo.communicate(timeout=10)
    assert echo.returncode == 0, err
    assert out == "data: 100.0\n---\n"


def test_hz_of_a_100_hz_publisher(controller, processes):
    publisher = processes.start("topic", "pub", "/cli_test/rate", "std_msgs/msg/Float64", "{data: 1.0}",
                                "-r", "100", "-p", "1000")
    hz = processes.start("topic", "hz", "/cli_test/rate", "--window", "100")
    # Read reports until one covers a full window (a loaded machine may take seconds to start).
    first = ""
    deadline = time.monotonic() + 30.0
    while "window: 100" not in first and time.monotonic() < deadline:
        ready, _, _ = select.select([hz.stdout], [], [], max(0.0, deadline - time.monotonic()))
        if not ready:
            break
        line = hz.stdout.readline()
        if not line:
            break
        first += line
    rc, out, err = Processes.interrupt(hz)
    out = first + out
    assert "Traceback" not in err, err
    reports = re.findall(r"average rate: (\d+\.\d{3})\n\tmin: (\d+\.\d{3})s max: (\d+\.\d{3})s "
                         r"std dev: (\d+\.\d{5})s window: (\d+)\n", out)
    assert reports, (out, err)
    # The figures of each report are of one window of periods (the rate itself is the machine's, not checked):
    # its mean (1/rate) lies between its min and max, and its std dev is at most half their span (Popoviciu).
    # Each to its printed rounding.
    for rate, low, high, std, window in ((float(r[0]), *map(float, r[1:4]), int(r[4])) for r in reports):
        assert rate > 0 and low - 5e-4 <= 1.0 / rate <= high + 5e-4, out
        assert 0.0 <= std <= (high - low) / 2 + 5e-4 + 5e-6, out
        assert 0 < window <= 100
    assert int(reports[-1][4]) == 100     # it read until a report covered the full window
    rc, _, err = Processes.interrupt(publisher)
    assert "Traceback" not in err, err


# --------------------------------------------------------------------------
# param
# --------------------------------------------------------------------------
def test_param_list_and_get(controller):
    listed = ros2("param", "list", "/pid_controller")
    assert listed.returncode == 0, listed.stderr
    names = [line.strip() for line in listed.stdout.splitlines()]
    assert {"kp", "ki", "kd", "anti_windup"} <= set(names)
    assert all(line.startswith("  ") for line in listed.stdout.splitlines())  # no header for one node
    assert names == sorted(names)

    typed = ros2("param", "list", "/pid_controller", "--param-type")
    assert "  kp (type: double)" in typed.stdout.splitlines()

    assert ros2("param", "get", "/pid_controller", "anti_windup").stdout == "String value is: clamping\n"
    assert ros2("param", "get", "/pid_controller", "kd", "--hide-type").stdout == "500.0\n"


def test_param_set_tunes_the_running_controller_and_reports_refusals(controller):
    try:
        result = ros2("param", "set", "/pid_controller", "kp", "3000.0")
        assert (result.returncode, result.stdout) == (0, "Set parameter successful\n"), result.stderr
        assert ros2("param", "get", "/pid_controller", "kp").stdout == "Double value is: 3000.0\n"

        refused = ros2("param", "set", "/pid_controller", "kp", "-1.0")
        assert refused.returncode == 0                   # ros2cli: the reason on stderr, exit 0
        # The descriptor's range refuses it in rclpy's words; NaN is outside every range.
        assert refused.stderr.strip() == ("Setting parameter failed: Parameter kp out of range Min: 0.0, Max: inf, "
                                          "value: -1.0")
        nan = ros2("param", "set", "/pid_controller", "kp", ".nan")
        assert nan.stderr.strip().startswith("Setting parameter failed: Parameter kp out of range")
        # kp is a declared double: another type is refused in rclpy's words, and kp stays a double.
        for value, kind in (("stiff", "STRING"), ("true", "BOOL"), ("[1.0, 2.0]", "DOUBLE_ARRAY")):
            wrong = ros2("param", "set", "/pid_controller", "kp", value)
            assert (wrong.returncode, wrong.stderr.strip()) == (
                0, f"Setting parameter failed: Wrong parameter type, expected 'Type.DOUBLE' got 'Type.{kind}'")
        assert ros2("param", "get", "/pid_controller", "kp").stdout == "Double value is: 3000.0\n"
        # An integer (ros2param types 2500 so) is that number as a double, as `-p kp:=2500` is at start-up.
        integer = ros2("param", "set", "/pid_controller", "kp", "2500")
        assert (integer.returncode, integer.stdout) == (0, "Set parameter successful\n"), integer.stderr
        assert ros2("param", "get", "/pid_controller", "kp").stdout == "Double value is: 2500.0\n"
        assert "    kp: 2500.0" in ros2("param", "dump", "/pid_controller").stdout.splitlines()
        refused_integer = ros2("param", "set", "/pid_controller", "kp", "-3")  # and the range still holds
        assert refused_integer.stderr.strip() == ("Setting parameter failed: Parameter kp out of range Min: 0.0, "
                                                  "Max: inf, value: -3.0")
    finally:
        ros2("param", "set", "/pid_controller", "kp", "2044.0")


# --------------------------------------------------------------------------
# errors: one line on stderr, exit code 1, no traceback
# --------------------------------------------------------------------------
def test_errors_are_one_line(controller):
    # a node that does not exist is never found: a short --timeout gives the same answer sooner
    checks = [
        (("param", "get", "/no_such_node", "kp", "--timeout", "0.3"), "Node not found"),
        (("param", "set", "/no_such_node", "kp", "1.0", "--timeout", "0.3"), "Node not found"),
        (("topic", "echo", "/cli_test/x", "foo_msgs/msg/Bar"), "The passed message type is invalid"),
        (("topic", "pub", "/cli_test/x", "std_msgs/msg/Nope", "{}"), "The passed message type is invalid"),
        (("topic", "pub", "/cli_test/x", "std_msgs/msg/Float64", "{data: [1"), "Malformed YAML"),
        (("topic", "pub", "/cli_test/x", "std_msgs/msg/Float64", "{dat: 1.0}"), "Failed to populate field"),
        (("topic", "pub", "/cli_test/x", "std_msgs/msg/UInt8", "{data: 300}"), "Failed to populate field"),
        (("topic", "pub", "/cli_test/x", "std_msgs/msg/Float64", "[1, 2]"),
         "The passed value needs to be a dictionary in YAML format"),
    ]
    for args, message in checks:
        result = ros2(*args)
        err = result.stderr
        assert result.returncode == 1, (args, result.stdout, err)
        assert len(err.strip().splitlines()) == 1, (args, err)
        if message == "Node not found":
            assert err.strip() == message, (args, err)
        assert err.startswith(message), (args, err)


# --------------------------------------------------------------------------
# the conversions, in process (no ROS graph)
# --------------------------------------------------------------------------
def test_parameter_values_are_typed_like_ros2cli():
    from rcl_interfaces.msg import ParameterType

    from quartercar_ros2cli.api.parameters import parameter_value

    assert parameter_value("3000.0").type == ParameterType.PARAMETER_DOUBLE
    assert parameter_value("3000").type == ParameterType.PARAMETER_INTEGER
    assert parameter_value("true").type == ParameterType.PARAMETER_BOOL
    assert parameter_value("[1.0, 2.0]").type == ParameterType.PARAMETER_DOUBLE_ARRAY
    for text in ("clamping", "nan", "{a: [1"):
        value = parameter_value(text)
        assert (value.type, value.string_value) == (ParameterType.PARAMETER_STRING, text)


def test_yaml_of_nested_messages_and_fixed_arrays():
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu

    from quartercar_ros2cli.api.message import fill_message, message_to_yaml

    imu = Imu()
    fill_message(imu, {"linear_acceleration": {"z": 9.81}, "orientation_covariance": [1] + [0] * 8})
    text = message_to_yaml(imu)
    assert "linear_acceleration:\n  x: 0.0\n  y: 0.0\n  z: 9.81\n" in text
    assert "orientation_covariance:\n- 1.0\n- 0.0\n" in text
    assert message_to_yaml(Clock()) == "clock:\n  sec: 0\n  nanosec: 0\n"
