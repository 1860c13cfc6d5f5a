"""Study files: a grid or a list of parameter sets x roads x controllers, read from YAML.

Every parameter a study names goes to the nodes exactly like `quartercar simulate --set name=value`
(Scenario.sets), so whatever a node declares can be swept, road seeds included. Errors name the
file and the line: PyYAML's marks for syntax errors, the composed node's marks for the rest.

    name: stiffness                     # default: the file's stem
    description: free text
    profile: step                       # or a list: one more axis
    controllers: [passive, p, pi, pid]  # default: every preset
    duration: 10.0                      # s of simulated time per run
    time_step: 0.001
    mode: lockstep
    set: {amplitude: 0.05}              # every run
    grid:                               # every combination of these lists
      suspension_stiffness: [9000, 18000, 27000]
    cases:                              # named sets, each combined with every grid point
      - {name: old, set: {}}
      - {name: new, set: {unsprung_mass: 90.0}}
    plot: {x: suspension_stiffness, metrics: [peak_body_displacement_m]}
"""
from __future__ import annotations

import itertools
import math
import os
import re
from dataclasses import dataclass, field

import numpy as np
import yaml

from quartercar_analysis.metrics import LOOP_HEALTH, run_metrics
from quartercar_controller.lqr import LqrSettings
from quartercar_controller.pid import PidSettings
from quartercar_controller.skyhook import GroundhookSettings, HybridSettings, SkyhookSettings
from quartercar_plant.actuator import ActuatorSettings
from quartercar_plant.model import QuarterCarParameters
from quartercar_plant.sensors import SensorSettings
from quartercar_plant.stepping import LoopSettings
from quartercar_scenario.scenario import CONTROLLER_PRESETS, NODE_PARAMETERS, SIMULATE_OPTIONS, Scenario, ScenarioError
from road_profile.profiles import PROFILES, RoadSettings, surface

TOP_KEYS = ("name", "description", "profile", "controllers", "duration", "time_step", "mode", "set", "grid",
            "cases", "plot")
CASE_KEYS = ("name", "set")
PLOT_KEYS = ("x", "metrics")
CASE_AXIS = "case"          # plot.x: the cases, in file order
PROFILE_AXIS = "profile"    # plot.x: the road profiles
DEFAULT_METRICS = ("peak_body_displacement_m", "rms_body_accel_mps2")
# Settings classes that validate a run's values before any process starts (the nodes validate the rest).
SETTINGS = (QuarterCarParameters, LoopSettings, ActuatorSettings, SensorSettings, RoadSettings, PidSettings,
            SkyhookSettings, GroundhookSettings, HybridSettings, LqrSettings)
# Keys the study file itself owns, or that the sweep sets per run.
OWNED = {"profile": "use the top-level 'profile' key (a name or a list)", "duration": "use the top-level 'duration'",
         "time_step": "use the top-level 'time_step'", "mode": "use the top-level 'mode'",
         "active_controller": "use 'controllers'"}
NAME = re.compile(r"[A-Za-z0-9_.-]+")


class StudyError(ValueError):
    """A malformed study file; the message is `FILE:LINE: what is wrong`."""


def known_metrics() -> tuple[str, ...]:
    """Every number a run reports, taken from the metric functions themselves (no copy to drift)."""
    zeros = np.zeros(2)
    names = run_metrics(np.array([0.0, 1e-3]), zeros, zeros, zeros, zeros, zeros, QuarterCarParameters())
    return (*names, *LOOP_HEALTH, "steps", "sim_time_s", "wall_time_s")


@dataclass(frozen=True)
class StudyRun:
    label: str              # unique, the recording's file stem
    case: str               # the case's name ("" without cases)
    profile: str
    controller: str
    values: dict            # this run's grid point
    scenario: Scenario


@dataclass
class Study:
    path: str
    name: str
    description: str = ""
    profiles: list[str] = field(default_factory=lambda: ["step"])
    controllers: list[str] = field(default_factory=lambda: list(CONTROLLER_PRESETS))
    duration: float = 10.0
    time_step: float = 1e-3
    mode: str = "lockstep"
    sets: dict = field(default_factory=dict)
    grid: dict = field(default_factory=dict)           # name -> list of values
    cases: list[tuple[str, dict]] = field(default_factory=list)
    plot_x: str = ""
    metrics: list[str] = field(default_factory=lambda: list(DEFAULT_METRICS))
    _runs: list | None = field(default=None, repr=False, compare=False)

    def runs(self) -> list[StudyRun]:
        """Cases x grid points x profiles x controllers, in that nesting order (built once: a scenario checks
        its road, and a random road is generated for that)."""
        if self._runs is None:
            self._runs = self._expand()
        return self._runs

    def _expand(self) -> list[StudyRun]:
        points = [dict(zip(self.grid, combo)) for combo in itertools.product(*self.grid.values())]
        out = []
        for case, case_sets in self.cases or [("", {})]:
            for point in points:
                for profile in self.profiles:
                    for controller in self.controllers:
                        label = f"{len(out):03d}-{profile}-{controller}"
                        scenario = Scenario(profile=profile, controller=controller, mode=self.mode,
                                            duration=self.duration, time_step=self.time_step,
                                            sets={**self.sets, **case_sets, **point}, label=label)
                        out.append(StudyRun(label, case, profile, controller, point, scenario))
        return out

    @property
    def varying(self) -> list[str]:
        """The axes of the study that take more than one value (the results table's key columns)."""
        axes = [CASE_AXIS] if self.cases else []
        axes += [PROFILE_AXIS] if len(self.profiles) > 1 else []
        return axes + list(self.grid)


# Reading -----------------------------------------------------------------------------------------
class _Reader:
    """Walks the composed YAML tree, so every error can name its line."""

    def __init__(self, path: str):
        self.path = path
        self._constructor = yaml.SafeLoader("")

    def fail(self, node, message: str):
        line = node.start_mark.line + 1 if node is not None else 1
        raise StudyError(f"{self.path}:{line}: {message}")

    def value(self, node):
        try:
            return self._constructor.construct_object(node, deep=True)
        except yaml.YAMLError as error:  # e.g. an unknown !tag: only construction sees it
            self.fail(node, f"YAML error: {getattr(error, 'problem', None) or error}")

    def mapping(self, node, what: str, keys=None) -> dict:
        """{key: (key node, value node)}; unknown and duplicate keys are errors."""
        if not isinstance(node, yaml.MappingNode):
            self.fail(node, f"{what} must be a mapping, got {_kind(node)}")
        out = {}
        for key_node, value_node in node.value:
            key = self.value(key_node) if isinstance(key_node, yaml.ScalarNode) else None
            if not isinstance(key, str):
                self.fail(key_node, f"{what}: keys must be names, got {_kind(key_node)}")
            if key in out:
                self.fail(key_node, f"{what}: duplicate key '{key}'")
            if keys is not None and key not in keys:
                self.fail(key_node, f"{what}: unknown key '{key}'; known: {', '.join(keys)}")
            out[key] = (key_node, value_node)
        return out

    def scalar(self, node, what: str, types, check=None, expected: str = ""):
        value = self.value(node) if isinstance(node, yaml.ScalarNode) else None
        if not isinstance(node, yaml.ScalarNode) or isinstance(value, bool) and bool not in types \
                or not isinstance(value, types) or value is None:
            self.fail(node, f"{what} must be {expected or _names(types)}, got {_kind(node)}")
        if check is not None and not check(value):
            self.fail(node, f"{what} must be {expected}, got {value!r}")
        return value

    def number(self, node, what: str, positive: bool = True) -> float:
        return float(self.scalar(node, what, (int, float),
                                 lambda v: math.isfinite(v) and (v > 0 or not positive),
                                 "a number > 0" if positive else "a finite number"))

    def names(self, node, what: str, allowed) -> list[tuple[str, object]]:
        """A name or a list of names from `allowed`, no repeats: [(name, node)]."""
        items = node.value if isinstance(node, yaml.SequenceNode) else [node]
        if not items:
            self.fail(node, f"{what} must not be empty")
        out, seen = [], set()
        expected = f"one of {', '.join(allowed)}"
        for item in items:
            name = self.scalar(item, what, (str,), lambda v: v in allowed, expected)
            if name in seen:
                self.fail(item, f"{what}: '{name}' is listed twice")
            seen.add(name)
            out.append((name, item))
        return out

    def parameter(self, key_node, name: str, value_node, what: str):
        """A node parameter: declared by some node, not one the study owns, of a valid value."""
        known = set().union(*NODE_PARAMETERS.values())
        if name in OWNED:
            self.fail(key_node, f"{what}: '{name}': {OWNED[name]}")
        if name in SIMULATE_OPTIONS:
            self.fail(key_node, f"{what}: '{name}' is set by the sweep for every run")
        if name not in known:
            self.fail(key_node, f"{what}: unknown parameter '{name}' (no node declares it); "
                                f"known: {', '.join(sorted(known))}")
        return self.scalar(value_node, f"{what}.{name}", (bool, int, float, str),
                           expected="a number, true/false or a string")

    def parameters(self, node, what: str) -> tuple[dict, dict]:
        """({name: value}, {name: (value node, what)})."""
        fields_ = self.mapping(node, what)
        values = {name: self.parameter(k, name, v, what) for name, (k, v) in fields_.items()}
        return values, {name: (v, what) for name, (_, v) in fields_.items()}


def _kind(node) -> str:
    if isinstance(node, yaml.MappingNode):
        return "a mapping"
    if isinstance(node, yaml.SequenceNode):
        return "a list"
    try:
        value = yaml.SafeLoader("").construct_object(node) if node is not None else None
    except yaml.YAMLError:
        return f"a {node.tag} value"
    return "nothing" if value is None else f"{type(value).__name__} {value!r}"


def _names(types) -> str:
    words = {bool: "true/false", int: "an integer", float: "a number", str: "a string"}
    return " or ".join(words[t] for t in types)


def load_study(path: str) -> Study:
    try:
        with open(path, encoding="utf-8") as stream:
            text = stream.read()
    except OSError as error:
        raise StudyError(f"{path}: {error.strerror}") from None
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark or error.context_mark
        raise StudyError(f"{path}:{mark.line + 1 if mark else 1}: YAML syntax error: {error.problem}") from None
    except yaml.YAMLError as error:
        raise StudyError(f"{path}: YAML error: {error}") from None
    reader = _Reader(path)
    if root is None:
        raise StudyError(f"{path}:1: empty study file; expected a mapping with keys {', '.join(TOP_KEYS)}")
    top = reader.mapping(root, "study", TOP_KEYS)
    stem = os.path.splitext(os.path.basename(path))[0]
    study = Study(path=path, name=stem)
    if "name" in top:
        study.name = reader.scalar(top["name"][1], "name", (str,), NAME.fullmatch, "letters, digits, _ . -")
    if "description" in top:
        study.description = reader.scalar(top["description"][1], "description", (str,)).strip()
    if "profile" in top:
        study.profiles = [n for n, _ in reader.names(top["profile"][1], "profile", PROFILES)]
    if "controllers" in top:
        study.controllers = [n for n, _ in reader.names(top["controllers"][1], "controllers", CONTROLLER_PRESETS)]
    if "duration" in top:
        study.duration = reader.number(top["duration"][1], "duration")
    if "time_step" in top:
        study.time_step = reader.number(top["time_step"][1], "time_step")
    if "mode" in top:
        study.mode = reader.scalar(top["mode"][1], "mode", (str,), lambda v: v in ("lockstep", "realtime"),
                                   "lockstep or realtime")
    set_nodes: dict = {}
    if "set" in top:
        study.sets, set_nodes = reader.parameters(top["set"][1], "set")
    grid_keys, grid_nodes = {}, {}
    if "grid" in top:
        for name, (key_node, list_node) in reader.mapping(top["grid"][1], "grid").items():
            if not isinstance(list_node, yaml.SequenceNode) or not list_node.value:
                reader.fail(list_node, f"grid.{name} must be a non-empty list of values, got {_kind(list_node)}")
            values = [reader.parameter(key_node, name, item, "grid") for item in list_node.value]
            if len(set(map(repr, values))) != len(values):
                reader.fail(list_node, f"grid.{name}: a value is listed twice")
            if name in study.sets:
                reader.fail(key_node, f"grid.{name}: also under 'set'; a parameter is either fixed or swept")
            study.grid[name], grid_keys[name], grid_nodes[name] = values, key_node, list_node.value
    case_nodes = [{}]
    if "cases" in top:
        case_nodes = _read_cases(reader, top["cases"][1], study, grid_keys)
    if "plot" in top:
        _read_plot(reader, top["plot"][1], study)
    else:
        study.plot_x = next(iter(study.grid), CASE_AXIS if study.cases else PROFILE_AXIS)
    _check_values(reader, study, set_nodes, case_nodes, grid_nodes)
    try:
        study.runs()  # whatever Scenario still refuses, refused now rather than mid-batch
    except ScenarioError as error:
        raise StudyError(f"{path}:1: {error}") from None
    return study


def _check_values(reader: _Reader, study: Study, set_nodes: dict, case_nodes: list[dict], grid_nodes: dict) -> None:
    """Every combination's values through the settings classes the nodes use, together (some limits
    depend on other values, a road on its profile); an error points at the value it names."""
    cases = study.cases or [("", {})]
    for (_, case_sets), case_where in zip(cases, case_nodes):
        for combo in itertools.product(*(range(len(v)) for v in study.grid.values())):
            values = {**study.sets, **case_sets, **{n: study.grid[n][i] for n, i in zip(study.grid, combo)}}
            where = {**set_nodes, **case_where, **{n: (grid_nodes[n][i], "grid") for n, i in zip(study.grid, combo)}}
            for settings in SETTINGS:
                mine = {k: v for k, v in values.items() if k in settings.names()}
                if not mine:
                    continue
                roads = [{"profile": p} for p in study.profiles] if settings is RoadSettings else [{}]
                for extra in roads:
                    try:
                        checked = settings(**mine, **extra)
                        if settings is RoadSettings:
                            surface(checked)  # a road file must exist, a random road must build
                    except (ValueError, TypeError) as error:
                        named = [k for k in mine if k in str(error)]
                        culprit = max(named, key=len) if named else next(iter(mine))
                        node, what = where[culprit]
                        reader.fail(node, f"{what}.{culprit}: {error}")


def _read_cases(reader: _Reader, node, study: Study, grid_keys: dict) -> list[dict]:
    if not isinstance(node, yaml.SequenceNode) or not node.value:
        reader.fail(node, f"cases must be a non-empty list of {{name, set}} mappings, got {_kind(node)}")
    nodes = []
    for index, item in enumerate(node.value):
        what = f"cases[{index}]"
        fields_ = reader.mapping(item, what, CASE_KEYS)
        if "name" not in fields_:
            reader.fail(item, f"{what}: needs a 'name'")
        name = reader.scalar(fields_["name"][1], f"{what}.name", (str,))
        if name in (c for c, _ in study.cases):
            reader.fail(fields_["name"][1], f"{what}.name: '{name}' is used twice")
        sets, where = reader.parameters(fields_["set"][1], f"{what}.set") if "set" in fields_ else ({}, {})
        clash = next((k for k in sets if k in grid_keys), None)
        if clash:
            reader.fail(fields_["set"][1], f"{what}.set.{clash}: also a grid axis; a parameter is either "
                                           "swept by the grid or set per case")
        study.cases.append((name, sets))
        nodes.append(where)
    return nodes


def _read_plot(reader: _Reader, node, study: Study) -> None:
    fields_ = reader.mapping(node, "plot", PLOT_KEYS)
    axes = [*study.grid, *([CASE_AXIS] if study.cases else []), PROFILE_AXIS]
    study.plot_x = axes[0]
    if "x" in fields_:
        study.plot_x = reader.scalar(fields_["x"][1], "plot.x", (str,), lambda v: v in axes,
                                     f"one of {', '.join(axes)}")
    if "metrics" in fields_:
        study.metrics = [n for n, _ in reader.names(fields_["metrics"][1], "plot.metrics", known_metrics())]
