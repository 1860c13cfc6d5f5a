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
    label: my-run            # names the default output file

Every error names the file and the line: `FILE:LINE: what is wrong`.
"""
from __future__ import annotations

import os

import yaml

from quartercar_common.node_support import StartupError, check_params_file
from quartercar_scenario.scenario import Scenario, ScenarioError

# key -> (the simulate flag its Scenario error names, the Python types it takes)
KEYS = {
    "profile": ("--profile", (str,)), "controller": ("--controller", (str,)), "mode": ("--mode", (str,)),
    "duration": ("--duration", (int, float)), "time_step": ("--time-step", (int, float)),
    "set": ("--set", (dict,)), "swaps": ("--swap", (list,)), "params": ("--params", (list,)),
    "road_from": ("--road-from", (str,)), "label": ("--label", (str,)),
}


def mapping_lines(path: str) -> tuple[dict, dict[str, int], int]:
    """Load a YAML mapping; return it, the line of each top-level key, and the first line.

    Raises ScenarioError "FILE:LINE: ..." for unreadable files, YAML syntax errors and non-mappings."""
    try:
        with open(path, encoding="utf-8") as stream:
            text = stream.read()
    except OSError as error:
        raise ScenarioError(f"{path}: cannot read: {error.strerror}") from None
    try:
        node = yaml.compose(text)
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f"{path}:{mark.line + 1}" if mark is not None else path
        raise ScenarioError(f"{where}: invalid YAML: {getattr(error, 'problem', None) or error}") from None
    if not isinstance(node, yaml.MappingNode) or not isinstance(data, dict):
        line = node.start_mark.line + 1 if node is not None else 1
        raise ScenarioError(f"{path}:{line}: expected a mapping of options (profile: ..., duration: ...)")
    lines = {}
    for key, value in node.value:
        lines[key.value] = key.start_mark.line + 1
        if isinstance(value, yaml.MappingNode):  # set: {kp: ...} -> "set.kp"
            lines.update({f"{key.value}.{k.value}": k.start_mark.line + 1 for k, _ in value.value})
    return data, lines, node.start_mark.line + 1


def load_scenario(path: str) -> Scenario:
    data, lines, first = mapping_lines(path)
    base = os.path.dirname(os.path.abspath(path))

    def fail(key: str, message: str):
        raise ScenarioError(f"{path}:{lines.get(key, lines.get(key.split('.')[0], first))}: {message}")

    for key, value in data.items():
        if key not in KEYS:
            fail(key, f"unknown option {key!r}; known: {', '.join(KEYS)}")
        types = KEYS[key][1]
        if isinstance(value, bool) or not isinstance(value, types):
            fail(key, f"{key} must be {' or '.join(t.__name__ for t in types)}, got {value!r}")
    swaps = []
    for item in data.get("swaps", []):
        if not (isinstance(item, list) and len(item) == 2 and isinstance(item[0], (int, float))
                and not isinstance(item[0], bool) and isinstance(item[1], str)):
            fail("swaps", f"each swap is [TIME_S, CONTROLLER], got {item!r}")
        swaps.append((float(item[0]), item[1]))
    params = [os.path.join(base, p) if isinstance(p, str) else p for p in data.get("params", [])]
    for entry in params:
        if not isinstance(entry, str):
            fail("params", f"params lists file names, got {entry!r}")
        try:
            check_params_file(entry)
        except StartupError as error:
            fail("params", str(error))
    sets = data.get("set", {})
    for name, value in sets.items():
        if not isinstance(value, (bool, int, float, str)):
            fail(f"set.{name}", f"set.{name} must be a number, string or boolean, got {value!r}")
    fields = {k: data[k] for k in ("profile", "controller", "mode", "label") if k in data}
    fields.update({k: float(data[k]) for k in ("duration", "time_step") if k in data})
    if "road_from" in data:
        fields["road_from"] = os.path.join(base, data["road_from"])
    try:
        return Scenario(**fields, sets=dict(sets), swaps=swaps, params_files=params)
    except ScenarioError as error:
        message = str(error)
        key = next((k for k, (flag, _) in KEYS.items() if message.startswith(flag)), None)
        if key is None:
            raise ScenarioError(f"{path}:{first}: {message}") from None
        detail = message[len(KEYS[key][0]):]
        if key == "set":  # "--set kp: ..." -> the line of set.kp
            key = f"set.{detail.split(':')[0].strip()}"
        fail(key, KEYS[key.split(".")[0]][0].lstrip("-").replace("-", "_") + detail)
