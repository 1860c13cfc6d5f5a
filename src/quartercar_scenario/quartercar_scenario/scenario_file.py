"""Scenario files: `quartercar simulate --scenario FILE.yaml`, the simulate options as YAML.

    profile: sine            # --profile
    controller: pid          # --controller
    mode: lockstep           # --mode
    duration: 10.0           # --duration, s
    time_step: 0.001         # --time-step, s
    set: {kp: 3000.0}        # --set NAME=VALUE, for whichever node declares NAME
    swaps: [[2.5, passive]]  # --swap TIME:CONTROLLER
    params: [gains.yaml]     # --params FILE (relative to the scenario file)
    road_from: earlier.mcap  # --road-from (relative to the scenario file)
    controller_command: python3 my_controller.py   # --controller-command (run from the current directory)
    label: my-run            # names the default output file

Every error names the file and the line: `FILE:LINE: what is wrong`.
"""
from __future__ import annotations

import os
import shlex

from quartercar_common.params_file import ParamsFileError, check_params_file
from quartercar_common.yaml_file import read_yaml
from quartercar_scenario.scenario import USER_CONTROLLER, Scenario, ScenarioError

# key -> (the Scenario setting it gives, the Python types it takes)
KEYS = {
    "profile": ("profile", (str,)), "controller": ("controller", (str,)), "mode": ("mode", (str,)),
    "duration": ("duration", (int, float)), "time_step": ("time_step", (int, float)),
    "set": ("sets", (dict,)), "swaps": ("swaps", (list,)), "params": ("params_files", (list,)),
    "road_from": ("road_from", (str,)), "label": ("label", (str,)),
    "controller_command": ("controller_command", (str, list)),
}


def load_scenario(path: str) -> Scenario:
    """The Scenario a scenario file describes, relative paths taken from the file's directory.

    Raises
    ------
    ScenarioError
        `FILE:LINE: what is wrong`, the line of the key or value it names.
    """
    document = read_yaml(path, error=ScenarioError)
    data = document.data
    if not isinstance(data, dict):
        document.fail((), "expected a mapping of options (profile: ..., duration: ...)")
    base = os.path.dirname(os.path.abspath(path))
    for key, value in data.items():
        if key not in KEYS:
            document.fail((key,), f"unknown option {key!r}; known: {', '.join(KEYS)}", at_key=True)
        types = KEYS[key][1]
        if isinstance(value, bool) or not isinstance(value, types):
            document.fail((key,), f"{key} must be {' or '.join(t.__name__ for t in types)}, got {value!r}")
    swaps = []
    for index, item in enumerate(data.get("swaps", [])):
        if not (isinstance(item, list) and len(item) == 2 and isinstance(item[0], (int, float))
                and not isinstance(item[0], bool) and isinstance(item[1], str)):
            document.fail(("swaps", index), f"each swap is [TIME_S, CONTROLLER], got {item!r}")
        swaps.append((float(item[0]), item[1]))
    params = []
    for index, entry in enumerate(data.get("params", [])):
        if not isinstance(entry, str):
            document.fail(("params", index), f"params lists file names, got {entry!r}")
        params.append(os.path.join(base, entry))
        try:
            check_params_file(params[-1])
        except ParamsFileError as error:
            document.fail(("params", index), str(error))
    sets = data.get("set", {})
    for name, value in sets.items():
        if not isinstance(value, (bool, int, float, str)):
            document.fail(("set", name), f"set.{name} must be a number, string or boolean, got {value!r}")
    fields = {k: data[k] for k in ("profile", "controller", "mode", "label") if k in data}
    if "controller_command" in data:
        command = data["controller_command"]
        if isinstance(command, list) and not all(isinstance(part, (str, int, float)) for part in command):
            document.fail(("controller_command",), f"controller_command lists the command's words, got {command!r}")
        fields["controller_command"] = shlex.split(command) if isinstance(command, str) else [str(p) for p in command]
        fields.setdefault("controller", USER_CONTROLLER)
    fields.update({k: float(data[k]) for k in ("duration", "time_step") if k in data})
    if "road_from" in data:
        fields["road_from"] = os.path.join(base, data["road_from"])
    try:
        return Scenario(**fields, sets=dict(sets), swaps=swaps, params_files=params)
    except ScenarioError as error:
        fail_at_setting(document, error)


def fail_at_setting(document, error: ScenarioError) -> None:
    """A Scenario's error at the line of the key that gives its setting (set.NAME for a node parameter)."""
    message = str(error)
    key = next((k for k, (setting, _) in KEYS.items() if setting == error.setting), None)
    prefix = error.name or error.setting
    if key is None or not message.startswith(prefix):
        document.fail((), message)
    if key == "set" and error.name:
        document.fail(("set", error.name), f"set {error.name}{message[len(prefix):]}", at_key=True)
    document.fail((key,), key + message[len(prefix):], at_key=True)
