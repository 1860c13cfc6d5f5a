"""A ros2cli command this subset lacks gets one line naming it and what to use instead, and exit code 2."""
from quartercar_ros2cli.main import main


def test_launch_names_the_command_and_the_alternative(capsys):
    assert main(["launch", "quartercar", "loop.launch.py"]) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith("ros2: error: 'launch' is not a command of this ros2")
    assert "run, bag, node, param, topic" in error and "`quartercar simulate`" in error and "\n" not in error


def test_a_typo_points_to_the_help(capsys):
    assert main(["topci", "list"]) == 2
    assert "'topci' is not a command of this ros2" in capsys.readouterr().err
