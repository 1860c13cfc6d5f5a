"""ros2cli behaviours of the subset: a command it lacks gets one line naming it and what to use instead (exit 2);
echo --timeout with nothing published ends with 0; topic type, topic info [-v], node info, param describe and dump."""
import pytest
from ros2_in_process import ros2_in_process

from quartercar_ros2cli.main import main


def test_launch_names_the_command_and_the_alternative(capsys):
    assert main(["launch", "quartercar", "loop.launch.py"]) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith("ros2: error: 'launch' is not a command of this ros2")
    assert "run, bag, interface, node, param, topic" in error and "`quartercar simulate`" in error and "\n" not in error


def test_a_typo_points_to_the_help(capsys):
    assert main(["topci", "list"]) == 2
    assert "'topci' is not a command of this ros2" in capsys.readouterr().err


def test_echo_with_a_timeout_and_nothing_published_ends_quietly_with_0(module_domain):
    done = ros2_in_process("topic", "echo", "/nobody/publishes", "std_msgs/msg/Float64", "--timeout", "0.5")
    assert (done.returncode, done.stdout, done.stderr.strip()) == (0, "", "")   # as ros2topic's echo


def test_topic_type_topic_info_and_node_info_show_the_endpoints(module_domain):
    """A publisher of the loop's QoS (RELIABLE, KEEP_LAST 5000) in this process; `topic info -v` prints it as ros2cli
    does (rclpy's TopicEndpointInfo). DDS discovery does not carry the history, so its depth shows as UNKNOWN there
    too."""
    import rclpy
    from std_msgs.msg import Float64

    from quartercar_common import contract

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("info_probe", context=context)
    node.create_publisher(Float64, "/info_probe/force", contract.loop_qos())
    try:
        kind = ros2_in_process("topic", "type", "/info_probe/force")
        assert (kind.returncode, kind.stdout) == (0, "std_msgs/msg/Float64\n")
        info = ros2_in_process("topic", "info", "/info_probe/force", "-v")
        assert info.returncode == 0, info.stderr
        lines = info.stdout.splitlines()
        assert lines[:3] == ["Type: std_msgs/msg/Float64", "", "Publisher count: 1"]
        assert "Node name: info_probe" in lines and "Endpoint type: PUBLISHER" in lines
        assert "  Reliability: RELIABLE" in lines and "  Durability: VOLATILE" in lines
        assert "  History (Depth): UNKNOWN" in lines
        assert "Subscription count: 0" in lines
        # nothing to discover for a name no one has: a short --spin-time gives the same answer sooner
        unknown = ros2_in_process("topic", "info", "/no/such/topic", "--spin-time", "0.3")
        assert (unknown.returncode, unknown.stderr.strip()) == (1, "Unknown topic '/no/such/topic'")
        about = ros2_in_process("node", "info", "/info_probe")
        lines = about.stdout.splitlines()
        assert about.returncode == 0 and lines[:2] == ["/info_probe", "  Subscribers:"], about.stdout
        publishers = lines[lines.index("  Publishers:") + 1:lines.index("  Service Servers:")]
        assert "    /info_probe/force: std_msgs/msg/Float64" in publishers
        assert lines[-2:] == ["  Action Clients:", ""]            # ros2node prints an empty section so
        missing = ros2_in_process("node", "info", "/nobody", "--spin-time", "0.3")
        assert (missing.returncode, missing.stderr.strip()) == (1, "Unable to find node '/nobody'")
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def _controller(*ros_args):
    import subprocess

    return subprocess.Popen(["ros2", "run", "quartercar_controller", "pid_controller", "--ros-args", *ros_args],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _ros2(*args):
    return ros2_in_process(*args)


def test_param_describe_and_a_dump_that_a_node_starts_from(module_domain, tmp_path):
    """describe shows the declared range; dump's file, given back with --params-file, restores a changed gain."""
    first = _controller()
    try:
        assert _ros2("param", "set", "/pid_controller", "kp", "3000.0", "--timeout", "10").returncode == 0
        described = _ros2("param", "describe", "/pid_controller", "kp").stdout.splitlines()
        assert described[:2] == ["Parameter name: kp", "  Type: double"]
        assert "    Min value: 0.0" in described and "    Max value: inf" in described
        dump = _ros2("param", "dump", "/pid_controller")
        assert dump.returncode == 0 and dump.stdout.startswith("/pid_controller:\n  ros__parameters:\n")
    finally:
        first.terminate()
        first.wait(10)
    path = tmp_path / "pid.yaml"
    path.write_text(dump.stdout)
    second = _controller("--params-file", str(path))
    try:
        assert _ros2("param", "get", "/pid_controller", "kp", "--timeout", "10").stdout == "Double value is: 3000.0\n"
    finally:
        second.terminate()
        second.wait(10)


@pytest.fixture(scope="module")
def controller(module_domain):
    """One pid_controller for the tests that only read its parameters or change kp (not the start-up's tests)."""
    process = _controller()
    try:
        yield process
    finally:
        process.terminate()
        process.wait(10)


def test_param_load_sets_a_dumped_and_edited_file_and_reports_refusals(controller, tmp_path):
    """dump, change kp in the file, load: get shows it (ros2param's load: one "Set parameter NAME successful" line
    each). A value the node refuses is "Set parameter kp failed: REASON" on stderr, exit 0, as ros2cli."""
    import yaml

    dump = _ros2("param", "dump", "/pid_controller", "--timeout", "10")
    assert dump.returncode == 0, dump.stderr
    params = yaml.safe_load(dump.stdout)
    params["/pid_controller"]["ros__parameters"]["kp"] = 2345.0
    path = tmp_path / "pid.yaml"
    path.write_text(yaml.safe_dump(params))
    load = _ros2("param", "load", "/pid_controller", str(path))
    assert load.returncode == 0, load.stderr
    # Each parameter of the file gets one line; those the node declared read-only (controller, time_step,
    # ...) are refused with rclpy's reason, on stderr.
    done = {line.split()[2]: line for line in load.stdout.splitlines()}
    failed = {line.split()[2]: line for line in load.stderr.splitlines() if line.startswith("Set parameter ")}
    assert sorted(done) + sorted(failed) and sorted([*done, *failed]) == \
        sorted(_flat(params["/pid_controller"]["ros__parameters"]))
    assert all(line == f"Set parameter {n} successful" for n, line in done.items())
    assert all(line == f"Set parameter {n} failed: Trying to set a read-only parameter: {n}."
               for n, line in failed.items())
    assert "kp" in done and "controller" in failed
    assert _ros2("param", "get", "/pid_controller", "kp").stdout == "Double value is: 2345.0\n"
    path.write_text("/pid_controller:\n  ros__parameters:\n    kp: -1.0\n")
    refused = _ros2("param", "load", "/pid_controller", str(path))
    assert (refused.returncode, refused.stdout) == (0, "")
    assert refused.stderr.strip().startswith("Set parameter kp failed: "), refused.stderr
    assert _ros2("param", "get", "/pid_controller", "kp").stdout == "Double value is: 2345.0\n"
    missing = _ros2("param", "load", "/nobody", str(path), "--timeout", "0.5")
    assert (missing.returncode, missing.stderr.strip()) == (1, "Node not found")


def _flat(values: dict, prefix: str = "") -> list[str]:
    """The dotted parameter names of a params file's nested ros__parameters (as rclpy unpacks them)."""
    names = []
    for key, value in values.items():
        name = f"{prefix}{key}"
        names += _flat(value, name + ".") if isinstance(value, dict) else [name]
    return names


def _definition(package: str, name: str) -> list[str]:
    """The lines of an installed .msg file: the reference `interface show` prints at the top level."""
    import sys
    from pathlib import Path

    return [line.rstrip() for line in (Path(sys.prefix) / "share" / package / "msg" / f"{name}.msg")
            .read_text().splitlines()]


def test_interface_show_expands_nested_types_under_their_field(capsys):
    """ros2interface's show: the file verbatim, each nested message type's fields one tab deeper under its field
    (without their comments, unless --all-comments); --no-comments drops comments and blank lines."""
    assert main(["interface", "show", "sensor_msgs/msg/JointState"]) == 0
    lines = capsys.readouterr().out.splitlines()
    header = _definition("sensor_msgs", "JointState").index("std_msgs/Header header")
    expanded = ["\tbuiltin_interfaces/Time stamp", "\t\tint32 sec", "\t\tuint32 nanosec", "\tstring frame_id"]
    reference = _definition("sensor_msgs", "JointState")
    assert lines == reference[:header + 1] + expanded + reference[header + 1:]
    assert main(["interface", "show", "sensor_msgs/msg/JointState", "--no-comments"]) == 0
    # A bare '#' carries no comment text for rosidl_adapter's parser, so ros2interface keeps those lines.
    bare = [line for line in reference if line == "#"]
    assert capsys.readouterr().out.splitlines() == [
        *bare, "std_msgs/Header header", *expanded, "string[] name", "float64[] position", "float64[] velocity",
        "float64[] effort"]
    assert main(["interface", "show", "std_msgs/msg/Float64"]) == 0
    assert capsys.readouterr().out.splitlines() == _definition("std_msgs", "Float64")


def test_interface_show_of_an_unknown_type_is_ros2interfaces_error(capsys):
    import sys

    assert main(["interface", "show", "std_msgs/msg/Nope"]) == 1
    assert capsys.readouterr().err.strip() == \
        f"Could not find the interface '{sys.prefix}/share/std_msgs/msg/Nope.idl'"
    assert main(["interface", "show", "nope_msgs/msg/X"]) == 1
    assert capsys.readouterr().err.strip() == "Unknown package 'nope_msgs'"
    assert main(["interface", "show", "std_msgs/Float64"]) == 1
    assert capsys.readouterr().err.strip() == "Invalid name 'std_msgs/Float64'. Expected three parts separated by '/'"


def test_echo_raw_and_include_message_info(module_domain):
    """--raw prints the serialized message as Python bytes (rclpy's serialize_message is the reference);
    -i prints rclpy's MessageInfo as YAML before each message; with --csv its values lead the line."""
    import threading

    import rclpy
    import yaml
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("echo_probe", context=context)
    publisher = node.create_publisher(Float64, "/echo_probe/value", 10)

    def echo(*options):
        """The echo in this process (--timeout bounds a failure only), meanwhile the publisher in a thread."""
        echoed = threading.Event()

        def publish():
            while not echoed.wait(0.05):  # the publisher's pace: the echo ends at the first message
                publisher.publish(Float64(data=1.5))

        thread = threading.Thread(target=publish)
        thread.start()
        try:
            done = ros2_in_process("topic", "echo", "/echo_probe/value", "std_msgs/msg/Float64", "--once",
                                   "--timeout", "30", *options)
        finally:
            echoed.set()
            thread.join()
        return done.returncode, done.stdout, done.stderr

    try:
        code, out, err = echo("--raw")
        assert (code, out) == (0, f"{serialize_message(Float64(data=1.5))}\n---\n"), err
        code, out, err = echo("-i")
        assert code == 0, err
        info, message, rest = out.split("---\n")
        assert set(yaml.safe_load(info)) == {"source_timestamp", "received_timestamp",
                                             "publication_sequence_number", "reception_sequence_number"}
        assert (message, rest) == ("data: 1.5\n", "")
        code, out, err = echo("-i", "--csv")
        fields = out.strip().split(",")
        # rclpy's MessageInfo order; Fast DDS gives no reception sequence number (None)
        assert code == 0 and len(fields) == 5 and fields[-1] == "1.5", out
        assert all(f.isdigit() for f in fields[:3]) and (fields[3].isdigit() or fields[3] == "None"), out
        code, out, err = echo("--raw", "-i")
        assert out.startswith("---Got new message, message info:---\n{") and \
            out.endswith(f"---Message data:---\n{serialize_message(Float64(data=1.5))}\n---\n"), out
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def _completions(line: str) -> list[str]:
    """What the shell would offer for `line` (argcomplete's protocol)."""
    import os
    import subprocess
    import tempfile

    with tempfile.NamedTemporaryFile("r") as answer:
        env = {**os.environ, "_ARGCOMPLETE": "1", "_ARGCOMPLETE_IFS": "\n", "COMP_LINE": line,
               "COMP_POINT": str(len(line)), "_ARGCOMPLETE_STDOUT_FILENAME": answer.name}
        subprocess.run(line.split()[:1], env=env, capture_output=True, timeout=60)
        return [word.strip() for word in answer.read().split("\n")]


def test_completion_of_the_new_verbs_and_options():
    assert _completions("ros2 param lo") == ["load"]
    assert _completions("ros2 interface show std_msgs/msg/Float6") == ["std_msgs/msg/Float64",
                                                                        "std_msgs/msg/Float64MultiArray"]
    assert {"--start-offset", "--start-paused"} <= set(_completions("ros2 bag play x.mcap --start-"))


def _latched_publisher(topic: str, msg_type, values, depth: int):
    """A node in this process that has published `values` on a TRANSIENT_LOCAL topic keeping the last `depth`
    (as the plant's /robot_description), before any echo starts; returns (node, context)."""
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("latched_probe", context=context)
    qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    publisher = node.create_publisher(msg_type, topic, qos)
    for value in values:
        publisher.publish(msg_type(data=value))
    return node, context


def test_echo_gets_a_latched_topics_message_with_or_without_the_type(module_domain):
    """The QoS follows the publishers whether the type is given or not: TRANSIENT_LOCAL here, so the message
    published before the echo started is delivered (with the type given it used to wait forever)."""
    import rclpy
    from std_msgs.msg import String

    node, context = _latched_publisher("/latched_probe/text", String, ['<robot name="probe"/>'], 1)
    try:
        for type_given in (["std_msgs/msg/String"], []):
            # --timeout bounds a failure only: a message ends the echo at once
            done = ros2_in_process("topic", "echo", "--once", "/latched_probe/text", *type_given, "--timeout", "15")
            assert (done.returncode, done.stdout) == (0, 'data: <robot name="probe"/>\n---\n'), \
                (type_given, done.stderr)
        # --field of a value that is no message prints it as Python does (ros2topic's): the URDF as it is
        field = ros2_in_process("topic", "echo", "--once", "/latched_probe/text", "--field", "data", "--timeout", "15")
        assert (field.returncode, field.stdout) == (0, '<robot name="probe"/>\n---\n'), field.stderr
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def test_echo_filter_prints_the_messages_the_expression_accepts(module_domain):
    """--filter EXPR (ros2topic's): m is the message, or the --field selected; Python's builtins are there.
    Five latched values are all delivered to each echo, in order."""
    import rclpy
    from std_msgs.msg import Float64

    node, context = _latched_publisher("/latched_probe/values", Float64, [1.0, 2.0, 3.0, 4.0, 5.0], 5)

    def echo(*options):
        done = ros2_in_process("topic", "echo", "/latched_probe/values", "std_msgs/msg/Float64", *options)
        return done.returncode, done.stdout, done.stderr.strip()

    try:
        assert echo("--once", "--filter", "m.data > 3.5", "--timeout", "15")[:2] == (0, "data: 4.0\n---\n")
        assert echo("--once", "--field", "data", "--filter", "abs(m - 2) < 0.5", "--timeout", "15")[:2] == \
            (0, "2.0\n---\n")
        assert echo("--csv", "--filter", "int(m.data) % 2 == 0", "--timeout", "3")[:2] == (0, "2.0\n4.0\n")
        assert echo("--filter", "m.data >")[0::2] == (1, "Invalid --filter expression: invalid syntax")
        assert echo("--filter", "m.nope", "--timeout", "15")[0::2] == \
            (1, "--filter expression failed: 'Float64' object has no attribute 'nope'")
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def test_stdout_is_line_buffered_unless_use_python_default_buffering(monkeypatch):
    """ros2cli's top-level option: by default stdout is made line-buffered (a pipe sees each line as it is
    printed); --use-python-default-buffering leaves Python's buffering as it is."""
    import io

    for options, line_buffered in (([], True), (["--use-python-default-buffering"], False)):
        stdout = io.TextIOWrapper(io.BytesIO(), encoding="utf-8")  # a pipe's stdout: block-buffered
        monkeypatch.setattr("sys.stdout", stdout)
        assert main([*options, "interface", "show", "std_msgs/msg/Bool"]) == 0
        assert stdout.line_buffering is line_buffered, options
        stdout.flush()
        assert "\nbool data\n" in stdout.buffer.getvalue().decode(), options


def test_completion_of_node_parameter_and_topic_names(controller):
    """<TAB> after `ros2 param set` offers the nodes, after a node its parameters (ros2param's completers; `param
    list` is the reference), after `ros2 topic echo` the topics: not the files here."""
    listed = _ros2("param", "list", "/pid_controller", "--timeout", "30")  # waits for the node to start
    assert listed.returncode == 0, listed.stderr
    parameters = [line.strip() for line in listed.stdout.splitlines()]
    assert {"kp", "ki", "kd", "anti_windup"} <= set(parameters)
    offered = _completions("ros2 param set /pid_controller ")   # argcomplete adds the options (ros2cli too)
    assert [word for word in offered if not word.startswith("-")] == parameters
    assert "--timeout" in offered and "--help" not in offered            # ros2cli leaves -h/--help out
    assert _completions("ros2 param get /pid_controller k") == [n for n in parameters if n.startswith("k")]
    assert _completions("ros2 param set /pid_con") == ["/pid_controller"]
    assert _completions("ros2 topic echo /actuator/forc") == ["/actuator/force", "/actuator/force_stamped"]
    # no such node: only the options (after the node's --timeout)
    assert all(word.startswith("-") for word in _completions("ros2 param set /no_such_node --timeout 0.5 "))
