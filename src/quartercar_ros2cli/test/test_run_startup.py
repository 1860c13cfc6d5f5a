"""`ros2 run` parses only its own verb before it execs the node: the other verbs' modules (rclpy, the message types,
numpy) stay unimported, so a node started with `ros2 run` pays for one interpreter's imports, its own."""
import subprocess
import sys

PROBE = """
import sys
from quartercar_ros2cli.main import main
rc = main(["run", "quartercar_plant", "no_such_executable"])
print(rc, sorted(m for m in ("rclpy", "numpy", "quartercar_ros2cli.verb.topic.echo") if m in sys.modules))
"""


def test_ros2_run_imports_no_other_verb_and_neither_rclpy_nor_numpy():
    done = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=60)
    assert done.stdout.split("\n")[0] == "1 []", done.stdout + done.stderr
    assert done.stderr == "No executable found\n"  # ros2run's words


def test_the_help_of_ros2_and_of_a_group_still_lists_every_command_and_verb():
    top = subprocess.run([sys.executable, "-m", "quartercar_ros2cli.main", "--help"], capture_output=True,
                         text=True, timeout=60).stdout
    for command in ("run", "bag", "interface", "node", "param", "topic"):
        assert f"\n    {command} " in top, command
    topic = subprocess.run([sys.executable, "-m", "quartercar_ros2cli.main", "topic", "--help"],
                           capture_output=True, text=True, timeout=60).stdout
    for verb in ("list", "info", "type", "echo", "hz", "pub"):
        assert f"\n    {verb} " in topic, verb
