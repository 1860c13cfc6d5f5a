"""ros2cli behaviours of the subset: a command it lacks gets one line naming it and what to use instead (exit 2);
echo --timeout with nothing published ends with 0."""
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
