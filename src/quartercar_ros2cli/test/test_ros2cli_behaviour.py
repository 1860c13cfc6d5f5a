"""ros2cli behaviours of the subset: a command it lacks gets one line naming it and what to use instead (exit 2);
echo --timeout with nothing published ends with 0; topic type, topic info [-v], node info, param describe and dump."""
from quartercar_ros2cli.main import main


def test_launch_names_the_command_and_the_alternative(capsys):
    assert main(["launch", "quartercar", "loop.launch.py"]) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith("ros2: error: 'launch' is not a command of this ros2")
    assert "run, bag, node, param, topic" in error and "`quartercar simulate`" in error and "\n" not in error


def test_a_typo_points_to_the_help(capsys):
    assert main(["topci", "list"]) == 2
    assert "'topci' is not a command of this ros2" in capsys.readouterr().err


def test_echo_with_a_timeout_and_nothing_published_ends_quietly_with_0(module_domain):
    import subprocess

    done = subprocess.run(["ros2", "topic", "echo", "/nobody/publishes", "std_msgs/msg/Float64", "--timeout", "0.5"],
                          capture_output=True, text=True, timeout=60)
    assert (done.returncode, done.stdout, done.stderr.strip()) == (0, "", "")   # as ros2topic's echo


def test_topic_type_topic_info_and_node_info_show_the_endpoints(module_domain):
    """A publisher of the loop's QoS (RELIABLE, KEEP_LAST 5000) in this process; `topic info -v` prints it as ros2cli
    does (rclpy's TopicEndpointInfo). DDS discovery does not carry the history, so its depth shows as UNKNOWN there
    too."""
    import subprocess

    import rclpy
    from std_msgs.msg import Float64

    from quartercar_common import contract

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("info_probe", context=context)
    node.create_publisher(Float64, "/info_probe/force", contract.loop_qos())
    try:
        kind = subprocess.run(["ros2", "topic", "type", "/info_probe/force"], capture_output=True, text=True,
                              timeout=60)
        assert (kind.returncode, kind.stdout) == (0, "std_msgs/msg/Float64\n")
        info = subprocess.run(["ros2", "topic", "info", "/info_probe/force", "-v"], capture_output=True, text=True,
                              timeout=60)
        assert info.returncode == 0, info.stderr
        lines = info.stdout.splitlines()
        assert lines[:3] == ["Type: std_msgs/msg/Float64", "", "Publisher count: 1"]
        assert "Node name: info_probe" in lines and "Endpoint type: PUBLISHER" in lines
        assert "  Reliability: RELIABLE" in lines and "  Durability: VOLATILE" in lines
        assert "  History (Depth): UNKNOWN" in lines
        assert "Subscription count: 0" in lines
        unknown = subprocess.run(["ros2", "topic", "info", "/no/such/topic"], capture_output=True, text=True,
                                 timeout=60)
        assert (unknown.returncode, unknown.stderr.strip()) == (1, "Unknown topic '/no/such/topic'")
        about = subprocess.run(["ros2", "node", "info", "/info_probe"], capture_output=True, text=True, timeout=60)
        lines = about.stdout.splitlines()
        assert about.returncode == 0 and lines[:2] == ["/info_probe", "  Subscribers:"], about.stdout
        publishers = lines[lines.index("  Publishers:") + 1:lines.index("  Service Servers:")]
        assert "    /info_probe/force: std_msgs/msg/Float64" in publishers
        assert lines[-2:] == ["  Action Clients:", ""]            # ros2node prints an empty section so
        missing = subprocess.run(["ros2", "node", "info", "/nobody"], capture_output=True, text=True, timeout=60)
        assert (missing.returncode, missing.stderr.strip()) == (1, "Unable to find node '/nobody'")
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def _controller(*ros_args):
    import subprocess

    return subprocess.Popen(["ros2", "run", "quartercar_controller", "pid_controller", "--ros-args", *ros_args],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _ros2(*args):
    import subprocess

    return subprocess.run(["ros2", *args], capture_output=True, text=True, timeout=60)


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
