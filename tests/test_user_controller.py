"""A user's controller executable as the run's controller: --controller-command and the pytest plugin's
quartercar_run fixture (examples/user_controller has the user's side: the node and its own test)."""
import fcntl
import json
import os
import shlex
import subprocess
import sys

import numpy as np
import pytest

import quartercar
from quartercar_scenario.domain_lease import LOCK_DIRECTORY

EXAMPLE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "examples", "user_controller",
                       "body_spring_controller.py")
COMMAND = f"{shlex.quote(sys.executable)} {shlex.quote(EXAMPLE)}"


def quartercar_cli(*args, timeout=120):
    return subprocess.run(["quartercar", *args], capture_output=True, text=True, timeout=timeout)


def test_simulate_runs_the_command_as_the_controller_with_its_own_arguments(tmp_path):
    output = tmp_path / "user.mcap"
    result = quartercar_cli("simulate", "--profile", "step", "--duration", "1", "--output", str(output), "--json",
                            "--controller-command", f"{COMMAND} --ros-args -p kp:=1000.0")
    assert result.returncode == 0, result.stderr
    metrics = json.loads(result.stdout)
    mine = quartercar.load(str(output))
    reference = quartercar.simulate(profile="step", controller="p", duration=1.0, set={"kp": 1000.0})
    np.testing.assert_array_equal(mine.body, reference.body)
    np.testing.assert_array_equal(mine.force, reference.force)
    assert metrics["overshoot_pct"] == reference.metrics["overshoot_pct"]
    assert metrics["recorded_fraction"]["/actuator/force"] == 1.0
    # The recording says what ran: the command and the node's own parameters, read from it.
    from quartercar_recording.reader import read_recording
    meta = read_recording(str(output)).metadata
    assert json.loads(meta["quartercar.scenario"]["controller_command"])[1] == EXAMPLE
    assert json.loads(meta["quartercar.parameters.user_controller"]["kp"]) == 1000.0


@pytest.mark.parametrize("args, message", [
    (["--controller-command", "no-such-controller-xyz"], "no-such-controller-xyz: not found"),
    (["--controller-command", COMMAND, "--controller", "pid"], "drop --controller pid"),
    (["--controller-command", COMMAND, "--engine", "offline"], "offline engine has no ROS"),
    (["--controller-command", COMMAND, "--swap", "0.5:passive"], "swaps and kill_controller_at need registered"),
    (["--controller-command", COMMAND, "--set", "model=half"], "drives the quarter car"),
    (["--controller-command", ""], "give the command"),
])
def test_a_bad_controller_command_is_one_line(args, message, capsys):
    from quartercar_cli.main import main  # in this process: the CLI refuses before anything starts

    assert main(["simulate", "--duration", "1", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err


def test_the_api_refuses_a_command_on_an_engine_without_processes():
    with pytest.raises(ValueError, match="^controller_command runs in a process of its own"):
        quartercar.simulate(controller_command=COMMAND, engine="inprocess")
    with pytest.raises(ValueError, match="drop controller='p'"):
        quartercar.simulate(controller="p", controller_command=COMMAND)


def test_the_fixture_gives_the_test_a_leased_domain_of_its_own(quartercar_run, module_domain):
    domain = int(os.environ["ROS_DOMAIN_ID"])
    assert domain != module_domain
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    fd = os.open(os.path.join(LOCK_DIRECTORY, f"{domain}.lock"), os.O_RDWR)
    try:
        with pytest.raises(BlockingIOError):  # held by the fixture's lease
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    finally:
        os.close(fd)
    run = quartercar_run(controller="pid", profile="step", duration=0.5, engine="inprocess")  # on that domain
    assert run.metrics["steps"] == 500
