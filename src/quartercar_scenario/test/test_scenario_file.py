"""Scenario files: what a good one gives, and the FILE:LINE of everything wrong in a bad one."""
import pytest

from quartercar_scenario.scenario import ScenarioError
from quartercar_scenario.scenario_file import load_scenario


def write(tmp_path, text, name="scenario.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_a_scenario_file_gives_the_scenario_with_paths_relative_to_it(tmp_path):
    write(tmp_path, "/**:\n  ros__parameters:\n    kp: 2000.0\n", "gains.yaml")
    path = write(tmp_path, "profile: sine\ncontroller: p\nduration: 2\nset:\n  sprung_mass: 300\n"
                           "swaps:\n  - [1.0, passive]\nparams: [gains.yaml]\n")
    scenario = load_scenario(path)
    assert (scenario.profile, scenario.controller, scenario.duration) == ("sine", "p", 2.0)
    assert scenario.sets == {"sprung_mass": 300} and scenario.swaps == ((1.0, "passive"),)
    assert scenario.params_files == (str(tmp_path / "gains.yaml"),)


@pytest.mark.parametrize("text,line,message", [
    ("profile: step\nduration: [10\n", 3, "malformed YAML: expected ',' or ']'"),
    ("- step\n", 1, "expected a mapping"),
    ("profile: step\nprofle: sine\n", 2, "unknown option 'profle'"),
    ("profile: step\nduration: ten\n", 2, "duration must be int or float"),
    ("profile: bumpy\n", 1, "profile must be one of"),
    ("duration: 1\nset:\n  kp: 1.0\n  no_such_parameter: 3\n", 4, "set no_such_parameter: no node declares"),
    ("set:\n  kp: [1, 2]\n", 2, "set.kp must be a number"),
    ("swaps:\n  - 2.0\n", 2, "each swap is [TIME_S, CONTROLLER]"),
    ("duration: 2\nswaps: [[5.0, passive]]\n", 2, "TIME must be in [0, duration)"),
    ("params: [missing.yaml]\n", 1, "missing.yaml"),
    ("duration: 1\ncontroller_command: no-such-controller-xyz --flag\n", 2, "no-such-controller-xyz: not found"),
    ("controller_command: [python3, {a: 1}]\n", 1, "controller_command lists the command's words"),
    ("controller: pid\ncontroller_command: python3 c.py\n", 2, "drop controller pid"),
])
def test_every_error_names_the_file_and_line(tmp_path, text, line, message):
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as error:
        load_scenario(path)
    assert str(error.value).startswith(f"{path}:{line}: "), str(error.value)
    assert message in str(error.value)
    assert "\n" not in str(error.value)


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(ScenarioError, match="nope.yaml: cannot read"):
        load_scenario(str(tmp_path / "nope.yaml"))


def test_a_controller_command_is_split_like_a_shell_line_or_taken_as_a_list(tmp_path):
    as_text = load_scenario(write(tmp_path, "controller_command: python3 'my controller.py' -x\n"))
    as_list = load_scenario(write(tmp_path, "controller_command: [python3, my controller.py, -x]\n", "b.yaml"))
    assert as_text.controller_command == as_list.controller_command == ("python3", "my controller.py", "-x")
    assert as_text.controller_node == "user_controller"
