"""Study files: a grid or a list of parameter sets x roads x controllers, read from YAML.

Every parameter a study names goes to the nodes exactly like `quartercar simulate --set name=value`
(Scenario.sets), so whatever a node declares can be swept, road seeds included. Errors name the
file and the line of the key or value they refuse (quartercar_common.yaml_file).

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

from quartercar_analysis.run import metric_keys
from quartercar_common.yaml_file import YamlFile, YamlFileError, read_yaml
from quartercar_controller.lqr import LqrSettings
from quartercar_controller.pid import PidSettings
from quartercar_controller.skyhook import GroundhookSettings, HybridSettings, SkyhookSettings
from quartercar_plant.actuator import ActuatorSettings
from quartercar_plant.model import QuarterCarParameters
from quartercar_plant.sensors import SensorSettings
from quartercar_plant.stepping import LoopSettings
from quartercar_scenario.scenario import OWNED_PARAMETERS, Scenario, ScenarioError, controller_names, node_parameters
from road_profile.roads import parameter_specs, pick_road, road_names

TOP_KEYS = ("name", "description", "profile", "controllers", "duration", "time_step", "mode", "set", "grid",
            "cases", "plot")
CASE_KEYS = ("name", "set")
PLOT_KEYS = ("x", "metrics")
CASE_AXIS = "case"          # plot.x: the cases, in file order
PROFILE_AXIS = "profile"    # plot.x: the road profiles
DEFAULT_METRICS = ("peak_body_displacement_m", "rms_body_accel_mps2")
# Settings classes that validate a run's values before any process starts (the nodes validate the rest; each
# profile's road its own parameters).
SETTINGS = (QuarterCarParameters, LoopSettings, ActuatorSettings, SensorSettings, PidSettings,
            SkyhookSettings, GroundhookSettings, HybridSettings, LqrSettings)
# Keys the study file itself owns, or that the sweep sets per run.
OWNED = {"profile": "use the top-level 'profile' key (a name or a list)", "duration": "use the top-level 'duration'",
         "time_step": "use the top-level 'time_step'", "mode": "use the top-level 'mode'",
         "active_controller": "use 'controllers'"}
NAME = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9_.-]*")  # a file name, never "." or ".." (nor hidden)


class StudyError(YamlFileError):
    """A malformed study file; the message is `FILE:LINE: what is wrong`."""


def known_metrics() -> tuple[str, ...]:
    """Every figure a run reports, taken from the registered metrics themselves (no copy to drift)."""
    return tuple(dict.fromkeys(key for keys in metric_keys().values() for key in keys))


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
    controllers: list[str] = field(default_factory=lambda: list(controller_names()))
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
    """Checks the document's values by their paths (tuples of keys and list indices), so every error can
    name its line."""

    def __init__(self, document: YamlFile):
        self.document = document

    def fail(self, path: tuple, message: str, at_key: bool = False):
        self.document.fail(path, message, at_key)

    def mapping(self, path: tuple, what: str, keys=None) -> dict:
        """The mapping at path; keys must be names, and from `keys` if given (duplicates are refused on reading)."""
        value = self.document.get(path)
        if not isinstance(value, dict):
            self.fail(path, f"{what} must be a mapping, got {_kind(value)}")
        for key in value:
            if not isinstance(key, str):
                self.fail((*path, key), f"{what}: keys must be names, got {_kind(key)}", at_key=True)
            if keys is not None and key not in keys:
                self.fail((*path, key), f"{what}: unknown key '{key}'; known: {', '.join(keys)}", at_key=True)
        return value

    def scalar(self, path: tuple, what: str, types, check=None, expected: str = ""):
        value = self.document.get(path)
        if isinstance(value, bool) and bool not in types or not isinstance(value, types):
            self.fail(path, f"{what} must be {expected or _names(types)}, got {_kind(value)}")
        if check is not None and not check(value):
            self.fail(path, f"{what} must be {expected}, got {value!r}")
        return value

    def number(self, path: tuple, what: str, positive: bool = True) -> float:
        return float(self.scalar(path, what, (int, float),
                                 lambda v: math.isfinite(v) and (v > 0 or not positive),
                                 "a number > 0" if positive else "a finite number"))

    def names(self, path: tuple, what: str, allowed) -> list[str]:
        """A name or a list of names from `allowed`, no repeats."""
        value = self.document.get(path)
        items = [(*path, i) for i in range(len(value))] if isinstance(value, list) else [path]
        if not items:
            self.fail(path, f"{what} must not be empty")
        out = []
        expected = f"one of {', '.join(allowed)}"
        for item in items:
            name = self.scalar(item, what, (str,), lambda v: v in allowed, expected)
            if name in out:
                self.fail(item, f"{what}: '{name}' is listed twice")
            out.append(name)
        return out

    def parameter(self, key_path: tuple, value_path: tuple, what: str):
        """A node parameter (the key ending key_path): declared by some node, not one the study owns, of a
        valid value."""
        name = key_path[-1]
        known = set().union(*node_parameters().values())
        if name in OWNED:
            self.fail(key_path, f"{what}: '{name}': {OWNED[name]}", at_key=True)
        if name in OWNED_PARAMETERS:
            self.fail(key_path, f"{what}: '{name}' is set by the sweep for every run", at_key=True)
        if name not in known:
            self.fail(key_path, f"{what}: unknown parameter '{name}' (no node declares it); "
                                f"known: {', '.join(sorted(known))}", at_key=True)
        return self.scalar(value_path, f"{what}.{name}", (bool, int, float, str),
                           expected="a number, true/false or a string")

    def parameters(self, path: tuple, what: str) -> tuple[dict, dict]:
        """({name: value}, {name: (value path, what)})."""
        names = self.mapping(path, what)
        values = {name: self.parameter((*path, name), (*path, name), what) for name in names}
        return values, {name: ((*path, name), what) for name in names}


def _kind(value) -> str:
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    return "nothing" if value is None else f"{type(value).__name__} {value!r}"


def _names(types) -> str:
    words = {bool: "true/false", int: "an integer", float: "a number", str: "a string"}
    return " or ".join(words[t] for t in types)


def load_study(path: str) -> Study:
    """The Study a study file describes, every value checked as the nodes would check it.

    Raises
    ------
    StudyError
        `FILE:LINE: what is wrong`, the line of the key or value it names.
    """
    document = read_yaml(path, error=StudyError)
    reader = _Reader(document)
    if document.data is None:
        document.fail((), f"empty study file; expected a mapping with keys {', '.join(TOP_KEYS)}")
    top = reader.mapping((), "study", TOP_KEYS)
    stem = os.path.splitext(os.path.basename(path))[0]
    study = Study(path=path, name=stem)
    if "name" in top:
        study.name = reader.scalar(("name",), "name", (str,), NAME.fullmatch,
                                    "letters, digits, _ . - (not first: .)")
    if "description" in top:
        study.description = reader.scalar(("description",), "description", (str,)).strip()
    if "profile" in top:
        study.profiles = reader.names(("profile",), "profile", road_names())
    if "controllers" in top:
        study.controllers = reader.names(("controllers",), "controllers", controller_names())
    if "duration" in top:
        study.duration = reader.number(("duration",), "duration")
    if "time_step" in top:
        study.time_step = reader.number(("time_step",), "time_step")
    if "mode" in top:
        study.mode = reader.scalar(("mode",), "mode", (str,), lambda v: v in ("lockstep", "realtime"),
                                   "lockstep or realtime")
    set_paths: dict = {}
    if "set" in top:
        study.sets, set_paths = reader.parameters(("set",), "set")
    grid_paths = {}
    if "grid" in top:
        for name, values in reader.mapping(("grid",), "grid").items():
            if not isinstance(values, list) or not values:
                reader.fail(("grid", name), f"grid.{name} must be a non-empty list of values, got {_kind(values)}")
            checked = [reader.parameter(("grid", name), ("grid", name, i), "grid") for i in range(len(values))]
            if len(set(map(repr, checked))) != len(checked):
                reader.fail(("grid", name), f"grid.{name}: a value is listed twice")
            if name in study.sets:
                reader.fail(("grid", name), f"grid.{name}: also under 'set'; a parameter is either fixed or swept",
                            at_key=True)
            study.grid[name] = checked
            grid_paths[name] = [("grid", name, i) for i in range(len(checked))]
    case_paths = [{}]
    if "cases" in top:
        case_paths = _read_cases(reader, study)
    if "plot" in top:
        _read_plot(reader, study)
    else:
        study.plot_x = next(iter(study.grid), CASE_AXIS if study.cases else PROFILE_AXIS)
    _check_values(reader, study, set_paths, case_paths, grid_paths)
    try:
        study.runs()  # whatever Scenario still refuses, refused now rather than mid-batch
    except ScenarioError as error:
        document.fail((), str(error))
    return study


def _check_values(reader: _Reader, study: Study, set_paths: dict, case_paths: list[dict], grid_paths: dict) -> None:
    """Every combination's values through the settings classes the nodes use, together (some limits
    depend on other values, a road on its profile); an error points at the value it names."""
    cases = study.cases or [("", {})]
    for (_, case_sets), case_where in zip(cases, case_paths):
        for combo in itertools.product(*(range(len(v)) for v in study.grid.values())):
            values = {**study.sets, **case_sets, **{n: study.grid[n][i] for n, i in zip(study.grid, combo)}}
            where = {**set_paths, **case_where, **{n: (grid_paths[n][i], "grid") for n, i in zip(study.grid, combo)}}
            checks = [(settings.names(), settings) for settings in SETTINGS]
            # Each profile's road, built: a road file must exist, a random road must build.
            checks += [({spec.name for spec in parameter_specs(p)},
                        lambda _profile=p, **mine: pick_road(_profile, mine)) for p in study.profiles]
            for names, check in checks:
                mine = {k: v for k, v in values.items() if k in names}
                if not mine:
                    continue
                try:
                    check(**mine)
                except (ValueError, TypeError) as error:
                    named = [k for k in mine if k in str(error)]
                    culprit = max(named, key=len) if named else next(iter(mine))
                    path, what = where[culprit]
                    reader.fail(path, f"{what}.{culprit}: {error}")


def _read_cases(reader: _Reader, study: Study) -> list[dict]:
    cases = reader.document.get(("cases",))
    if not isinstance(cases, list) or not cases:
        reader.fail(("cases",), f"cases must be a non-empty list of {{name, set}} mappings, got {_kind(cases)}")
    paths = []
    for index in range(len(cases)):
        item, what = ("cases", index), f"cases[{index}]"
        fields_ = reader.mapping(item, what, CASE_KEYS)
        if "name" not in fields_:
            reader.fail(item, f"{what}: needs a 'name'")
        name = reader.scalar((*item, "name"), f"{what}.name", (str,))
        if name in (c for c, _ in study.cases):
            reader.fail((*item, "name"), f"{what}.name: '{name}' is used twice")
        sets, where = reader.parameters((*item, "set"), f"{what}.set") if "set" in fields_ else ({}, {})
        grid_clash = next((k for k in sets if k in study.grid), None)
        if grid_clash:
            reader.fail((*item, "set"), f"{what}.set.{grid_clash}: also a grid axis; a parameter is either "
                                        "swept by the grid or set per case")
        study.cases.append((name, sets))
        paths.append(where)
    return paths


def _read_plot(reader: _Reader, study: Study) -> None:
    fields_ = reader.mapping(("plot",), "plot", PLOT_KEYS)
    axes = [*study.grid, *([CASE_AXIS] if study.cases else []), PROFILE_AXIS]
    study.plot_x = axes[0]
    if "x" in fields_:
        study.plot_x = reader.scalar(("plot", "x"), "plot.x", (str,), lambda v: v in axes,
                                     f"one of {', '.join(axes)}")
    if "metrics" in fields_:
        study.metrics = reader.names(("plot", "metrics"), "plot.metrics", known_metrics())
