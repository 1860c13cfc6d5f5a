"""Composed runs: every node in one process (quartercar_scenario.container), loop topics in-process."""
import json
import subprocess
import sys

import numpy as np
import pytest

from quartercar_analysis.recording_metrics import load_run
from quartercar_recording.reader import read_recording
from quartercar_scenario.scenario import Scenario

LOOP_TOPICS = ("/plant/joint_states", "/plant/imu", "/plant/road", "/actuator/force", "/actuator/force_stamped",
               "/clock")


def test_a_composed_run_records_the_same_data_as_separate_processes(runner, tmp_path):
    # the step at 0.1 s, so that the PID answers it before the swap to passive at 0.3 s
    scenario = Scenario(profile="step", controller="pid", duration=0.6, swaps=[(0.3, "passive")],
                        sets={"start_time": 0.1})
    separate = runner.run(scenario, str(tmp_path / "separate.mcap"))
    together = runner.run(scenario, str(tmp_path / "composed.mcap"), composed=True)
    assert separate.status == together.status == "finished"
    assert together.plant_summary["controller_switches"] == separate.plant_summary["controller_switches"] == 1
    a, b = read_recording(separate.output), read_recording(together.output)
    for topic in LOOP_TOPICS:
        assert a.message_counts[topic] == b.message_counts[topic], topic
        for column, values in a.topics[topic].items():
            if column in ("log_time_ns", "publish_time_ns", "name"):
                continue  # arrival times differ, data must not
            other = b.topics[topic][column]
            if topic.startswith("/actuator/"):  # two controllers answer each step, in either order
                values, other = np.sort(values, axis=0), np.sort(other, axis=0)
            np.testing.assert_array_equal(values, other, err_msg=f"{topic} {column}")
    assert b.message_counts["/plant/joint_states"] == 600
    assert b.message_counts["/actuator/force_stamped"] == 1200  # both controllers answer every step
    assert load_run(together.output).params == load_run(separate.output).params


def test_a_composed_run_serves_parameters_and_reports_divergence(runner, tmp_path):
    # The report's section 4.5 parameters with its suspension stiffness of 1800 N/m make the PI loop unstable.
    unstable = {"suspension_stiffness": 1800, "unsprung_mass": 90, "tire_stiffness": 170000, "tire_damping": 900}
    result = runner.run(Scenario(profile="step", controller="pi", duration=20.0, sets=unstable),
                        str(tmp_path / "unstable.mcap"), composed=True)
    assert result.status == "diverged" and "state diverged at t=" in result.message
    recording = read_recording(result.output)
    assert recording.complete
    # Provenance comes from the nodes' parameter services, served by the container's executor.
    assert json.loads(recording.metadata["quartercar.parameters.plant"]["suspension_stiffness"]) == 1800
    assert json.loads(recording.metadata["quartercar.parameters.pi_controller"]["ki"]) > 0


def test_killing_a_controller_needs_separate_processes():
    from quartercar_scenario import engines
    from quartercar_scenario.scenario import ScenarioError

    for engine in ("composed", "inprocess"):
        with pytest.raises(ScenarioError, match="^kill_controller_at needs the nodes in separate processes"):
            engines.checked(Scenario(duration=1.0, kill_controller_at=0.5), engine, engines.RunOptions())


@pytest.mark.parametrize("content,message", [
    ("[", "not JSON"),
    ("[]", "non-empty list"),
    ('[{"package": "x", "executable": "y", "name": "z", "ros_args": []}]', "cannot be composed"),
])
def test_a_bad_composition_file_is_one_line_and_exit_2(tmp_path, content, message):
    path = tmp_path / "composition.json"
    path.write_text(content)
    done = subprocess.run([sys.executable, "-m", "quartercar_scenario.container", str(path)], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 2
    assert message in done.stderr and len(done.stderr.strip().splitlines()) == 1
