"""A scenario: which nodes run with which parameters. Pure data, no processes, no ROS.

A Scenario is immutable: an engine builds its node specs (nodes(), recorder()) with what belongs to one run
(its run_id) passed in. Its errors (ScenarioError) name the setting (`profile must be one of ...`, `kp: no node
declares 'kp'`); the command line maps settings to its flags. `sets` reaches every node that declares the
name; the names each node declares come from the settings classes the nodes declare them from (node_specs).
"""
from __future__ import annotations

import dataclasses
import datetime
import functools
import itertools
import math
import os
import shutil
from dataclasses import dataclass, field

from quartercar_common import contract
from quartercar_common.settings import SettingSpec
from quartercar_common.yaml_file import YamlFileError, load_yaml_text
from quartercar_controller import interface
from quartercar_controller.pid import PidController
from quartercar_controller.schedule import HOST_PARAMETERS
from quartercar_plant.model import QuarterCarParameters
from quartercar_plant.node_settings import declared_settings
from quartercar_plant.sensors import SensorSettings
from quartercar_plant.stepping import LoopSettings, corner_node_name
from quartercar_plant.vehicles import CORNERS, TRACKS, ModelSettings, VehicleParameters, corner_quarter_car
from road_profile.roads import RECORDED, peak_height, pick_road, road_names, road_node_specs

# The controller of a run whose controller is a user's executable (--controller-command): its node is
# user_controller, whatever the executable calls it (remapped with __node:=, as ros2 launch's name= does).
USER_CONTROLLER = "user"


@functools.cache
def controller_names() -> tuple[str, ...]:
    """Every registered controller (entry points quartercar.controllers), ours and other distributions'."""
    return tuple(interface.registered())


@functools.cache
def pid_presets() -> tuple[str, ...]:
    """The registered controllers that are the PID with other defaults (p, pi, pid): loop and tune take them."""
    return tuple(n for n in controller_names() if issubclass(interface.controller_class(n), PidController))


@functools.cache
def node_specs() -> dict[str, dict[str, SettingSpec]]:
    """The specs of the parameters each node declares, by node name (a controller's: <name>_controller):
    the settings classes the nodes declare their parameters from, so a value is checked by the node's rule."""
    out = {
        "plant": {spec.name: spec for cls in declared_settings() for spec in cls.specs()},
        "road": {spec.name: spec for profile in road_names() for spec in road_node_specs(profile)},
    }
    for name in controller_names():
        specs = interface.parameter_specs(interface.controller_class(name))
        out[Scenario.node_name(name)] = {spec.name: spec for spec in (*specs, *HOST_PARAMETERS)}
    return out


@functools.cache
def node_parameters() -> dict[str, frozenset[str]]:
    """The parameters each node declares, by node name (a controller's: <name>_controller)."""
    return {node: frozenset(specs) for node, specs in node_specs().items()}


def preset_gains(preset: str) -> dict[str, float]:
    """kp, ki and kd of a PID preset: the report's gains, its Parameters' defaults."""
    defaults = interface.controller_class(preset).Parameters()
    return {"kp": defaults.kp, "ki": defaults.ki, "kd": defaults.kd}


# Node parameters a run sets itself, so `sets` must not fight them: the Scenario setting that gives each
# (mode, swaps, ...; model: one controller per corner), or "" where the engine sets it (the plant's start, the
# run's id).
OWNED_PARAMETERS = {
    "mode": "mode", "duration": "duration", "time_step": "time_step", "profile": "profile",
    "use_sim_time": "mode", "switch_schedule": "swaps", "active_controller": "controller", "track": "right_road",
    "corner": "model", "controller": "controller", "autostart": "", "min_state_subscribers": "", "run_id": "",
    "wheelbase_delay": "",
}


class ScenarioError(ValueError):
    """A bad scenario setting. setting: the Scenario field it is about ("profile", "sets", ...); name: the node
    parameter within sets or right_road, if any; instead: the setting to use instead. The message starts with
    the name, else with the setting, so a front end can put its own words for them (the CLI: its flags)."""

    def __init__(self, message: str, setting: str = "", name: str = "", instead: str = ""):
        super().__init__(message)
        self.setting, self.name, self.instead = setting, name, instead


def check_set_name(name: str) -> None:
    """A node parameter `sets` may give: declared by some node, and not one the run sets itself."""
    if name in OWNED_PARAMETERS:
        owner = OWNED_PARAMETERS[name]
        raise ScenarioError(f"{name}: {f'the setting {owner} gives it' if owner else 'the engine sets it'}",
                            "sets", name, owner)
    known = set().union(*node_parameters().values())
    if name not in known:
        raise ScenarioError(f"{name}: no node declares '{name}'; known: {', '.join(sorted(known))}", "sets", name)


DEFAULT_DURATION = 10.0  # s, unless --road-from gives the recording's
# What a run keeps per step, rounded up: its recording on disk, and the metrics' columns read back from it
# (the figures: src/quartercar_scenario/README.md). A run that would keep more than the cap is refused.
BYTES_PER_STEP = 1000
MAX_RUN_BYTES_VARIABLE = "QUARTERCAR_MAX_RUN_BYTES"
DEFAULT_MAX_RUN_BYTES = 4 * 2**30


def max_run_bytes() -> int:
    """The memory cap of one run: $QUARTERCAR_MAX_RUN_BYTES, else DEFAULT_MAX_RUN_BYTES."""
    text = os.environ.get(MAX_RUN_BYTES_VARIABLE, "").strip()
    if not text:
        return DEFAULT_MAX_RUN_BYTES
    try:
        value = int(float(text))
    except ValueError:
        value = 0
    if value <= 0:
        raise ScenarioError(f"{MAX_RUN_BYTES_VARIABLE} must be a number of bytes > 0, got {text!r}",
                            MAX_RUN_BYTES_VARIABLE)
    return value


def recording_duration(path: str) -> float:
    """The span of the road an earlier recording replays (its road samples, else the plant's road), s."""
    from quartercar_recording.reader import read_recording  # noqa: PLC0415 - only --road-from needs it

    try:
        recording = read_recording(path, topics=(contract.ROAD_SAMPLE, contract.PLANT_ROAD))
    except (OSError, ValueError) as error:
        raise ScenarioError(f"road_from {path}: {error}", "road_from") from None
    for topic in (contract.ROAD_SAMPLE, contract.PLANT_ROAD):
        stamps = recording.topics.get(topic, {}).get("stamp_s")
        if stamps is not None and len(stamps) > 1:
            return float(stamps.max() - stamps.min())
    raise ScenarioError(f"road_from {path}: no {contract.ROAD_SAMPLE} or {contract.PLANT_ROAD} messages to replay",
                        "road_from")


def parse_value(text: str):
    """ROS-style scalar parsing, numbers as YAML 1.2 reads them: 3000 -> int, 3000.0 and 1e4 -> float,
    true -> bool, else str."""
    try:
        value = load_yaml_text(text)
    except YamlFileError:
        return text
    return value if isinstance(value, (bool, int, float, str)) else text


def parse_sets(items: list[str], option: str = "--set") -> dict:
    sets = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise ScenarioError(f"{option} expects NAME=VALUE, got {item!r}")
        sets[name.strip()] = parse_value(value.strip())
    return sets


@dataclass
class NodeSpec:
    package: str
    executable: str
    name: str
    parameters: dict = field(default_factory=dict)
    params_files: list[str] = field(default_factory=list)
    command: list[str] = field(default_factory=list)  # a user's executable and its arguments, run instead
    remappings: dict[str, str] = field(default_factory=dict)   # topic name -> name, as ros2 run's -r FROM:=TO

    def ros_args(self) -> list[str]:
        args = ["--ros-args", "-r", f"__node:={self.name}"]
        for source, target in self.remappings.items():
            args += ["-r", f"{source}:={target}"]
        for path in self.params_files:
            args += ["--params-file", path]
        for key, value in self.parameters.items():
            args += ["-p", f"{key}:={format_value(value)}"]
        return args


def format_value(value) -> str:
    if value == "":
        return "''"  # rcl cannot parse an empty override
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


class FrozenDict(dict):
    """A dict that refuses changes: a Scenario's sets and right_road, so that nothing changes a scenario after
    its checks. It pickles (the study's pool sends scenarios to its workers) and serialises as a plain dict."""

    def _refuse(self, *_args, **_kwargs):
        raise TypeError("a Scenario is immutable: make a new one (dataclasses.replace) instead of changing it")

    __setitem__ = __delitem__ = clear = pop = popitem = setdefault = update = __ior__ = _refuse

    def __reduce__(self):
        return (type(self), (dict(self),))


@dataclass(frozen=True)
class Scenario:
    profile: str = "step"
    controller: str = "pid"
    mode: str = "lockstep"
    duration: float | None = None   # None: DEFAULT_DURATION, or the length of the road_from recording
    time_step: float = 1e-3
    sets: dict = field(default_factory=dict)
    params_files: tuple[str, ...] = ()
    label: str = ""
    road_from: str = ""     # an earlier recording whose road this run replays
    swaps: tuple[tuple[float, str], ...] = ()   # (sim time s, preset): scripted controller switches
    kill_controller_at: float | None = None      # sim time s: SIGKILL the active controller (watchdog demo)
    right_road: dict = field(default_factory=dict)  # full car: the right track's road settings that differ
    controller_command: tuple[str, ...] = ()  # a user's executable as the controller node

    def __post_init__(self):
        # Frozen: the normalised values are set once, here, on copies of what was given.
        for name, value in (("sets", FrozenDict(self.sets)), ("right_road", FrozenDict(self.right_road)),
                            ("params_files", tuple(self.params_files)),
                            ("swaps", tuple((when, preset) for when, preset in self.swaps)),
                            ("controller_command", tuple(str(part) for part in self.controller_command))):
            object.__setattr__(self, name, value)
        if self.profile not in road_names():
            raise ScenarioError(f"profile must be one of {', '.join(road_names())}, got {self.profile!r}", "profile")
        if self.controller_command or self.controller == USER_CONTROLLER:
            self._check_command()
        elif self.controller not in controller_names():
            raise ScenarioError(f"controller must be one of {', '.join(controller_names())}, got "
                                f"{self.controller!r}", "controller")
        if self.mode not in ("lockstep", "realtime"):
            raise ScenarioError(f"mode must be lockstep or realtime, got {self.mode!r}", "mode")
        if self.road_from and not os.path.isfile(self.road_from):
            raise ScenarioError(f"road_from {self.road_from}: no such file", "road_from")
        if self.duration is None:
            object.__setattr__(self, "duration",
                               recording_duration(self.road_from) if self.road_from else DEFAULT_DURATION)
        self._check_steps()
        for name in self.sets:
            check_set_name(name)
        self._check_set_values()
        self._check_params_values()
        for when, preset in self.swaps:
            if preset not in controller_names() or not (0 <= when < self.duration):
                raise ScenarioError(f"swaps {when}:{preset}: TIME must be in [0, duration) and CONTROLLER one of "
                                    f"{', '.join(controller_names())}", "swaps")
        if self.kill_controller_at is not None and not (0 <= self.kill_controller_at < self.duration):
            raise ScenarioError(f"kill_controller_at {self.kill_controller_at}: must be in [0, duration)",
                                "kill_controller_at")
        if not self.road_from:
            self._check_road()
        self._check_model()
        vehicle = "" if self.model == "quarter" else f"-{self.model}"
        object.__setattr__(self, "label", self.label or
                           f"{'replay' if self.road_from else self.profile}-{self.controller}{vehicle}")

    def _check_steps(self) -> None:
        """duration and time_step, each by its rule, and the memory their steps would take, before any node starts."""
        if isinstance(self.duration, bool) or not isinstance(self.duration, (int, float)) or not (
                self.duration > 0 and math.isfinite(self.duration)):  # the plant's 0 ("until stopped") is not a run's
            raise ScenarioError(f"duration must be a finite number > 0 s, got {self.duration!r}", "duration")
        try:
            LoopSettings.spec("time_step").check(self.time_step)  # the plant's own rule, before any node starts
        except ValueError as error:
            raise ScenarioError(str(error), "time_step") from None
        steps = self.duration / self.time_step
        need, cap = steps * BYTES_PER_STEP, max_run_bytes()
        if need > cap:
            raise ScenarioError(f"duration {self.duration:g} s is {steps:.3g} steps of {self.time_step:g} s, "
                                f"about {need / 2**30:.3g} GiB at {BYTES_PER_STEP} B a step: over the "
                                f"{cap / 2**30:.3g} GiB a run may take (${MAX_RUN_BYTES_VARIABLE} raises it)",
                                "duration")

    def _check_set_values(self) -> None:
        """Each --set value by the rule of every node that declares it, the rule the node applies at start-up."""
        for name, value in self.sets.items():
            for specs in node_specs().values():
                if name in specs:
                    try:
                        specs[name].check(value)
                    except ValueError as error:  # "NAME must be ...": the node's own words
                        raise ScenarioError(str(error), "sets", name) from None

    def _check_params_values(self) -> None:
        """Each value of a --params file for a node of this run (by name, or /** for all) by that node's rule:
        `FILE:LINE: NAME must be ...`, before any node starts."""
        from quartercar_common.params_file import ParamsFileError, read_params_document  # noqa: PLC0415

        specs = node_specs()
        for path in self.params_files:
            try:
                document = read_params_document(path)
            except ParamsFileError as error:
                raise ScenarioError(str(error), "params_files") from None
            for section, values in document.data.items():
                nodes = self.run_nodes() if str(section).strip("/") in ("**", "*") else [str(section).strip("/")]
                for name, value in values["ros__parameters"].items():
                    for node in (n for n in nodes if name in specs.get(n, {})):
                        try:
                            specs[node][name].check(value)
                        except ValueError as error:
                            raise ScenarioError(f"{document.where((section, 'ros__parameters', name))}: "
                                                f"{error}", "params_files") from None

    def run_nodes(self) -> list[str]:
        """The names (node_specs' keys) of the kinds of node this run starts: road, plant and its controllers."""
        presets = dict.fromkeys([self.controller, *(preset for _, preset in self.swaps)])
        return ["road", "plant", *(self.node_name(p) for p in presets if p != USER_CONTROLLER)]

    def unused_set_warnings(self) -> list[str]:
        """One line per --set that no node of this run declares (a parameter of a controller not in the run)."""
        run = self.run_nodes()
        lines = []
        for name in self.sets:
            declared = [node for node, names in node_parameters().items() if name in names]
            if declared and not set(declared) & set(run):
                lines.append(f"{name} is ignored: no node of this run declares it (declared by "
                             f"{', '.join(declared)}; this run has {', '.join(run)})")
        return lines

    def _check_command(self) -> None:
        """A user's controller executable: one quarter-car controller node, the only one of the run."""
        if not self.controller_command:
            raise ScenarioError(f"controller {USER_CONTROLLER} is a controller_command's; give the command",
                                "controller")
        if self.controller != USER_CONTROLLER:
            raise ScenarioError(f"controller_command runs the controller; drop controller {self.controller}",
                                "controller_command")
        if shutil.which(self.controller_command[0]) is None:
            raise ScenarioError(f"controller_command: {self.controller_command[0]}: not found, or not an executable "
                                "file", "controller_command")
        if self.swaps or self.kill_controller_at is not None:
            raise ScenarioError("controller_command: swaps and kill_controller_at need registered controllers",
                                "controller_command")
        if self.sets.get("model", "quarter") != "quarter":
            raise ScenarioError("controller_command: a user's controller drives the quarter car (one corner)",
                                "controller_command")

    def _check_model(self) -> None:
        try:
            settings = ModelSettings(**{k: v for k, v in self.sets.items() if k in ModelSettings.names()})
        except ValueError as error:
            raise ScenarioError(str(error), "sets", "model") from None
        quarter = settings.model == "quarter"
        # vehicle_speed is also the road's (distance-based roads), so it is not refused for the quarter car.
        wrong = set(VehicleParameters.names() if quarter else QuarterCarParameters.names()) & set(self.sets)
        if wrong:
            which = "the half and full car (model=half|full)" if quarter else "the quarter car"
            raise ScenarioError(f"{sorted(wrong)[0]}: a parameter of {which}, not of model={settings.model}",
                                "sets", sorted(wrong)[0])
        sensors = {k: v for k, v in self.sets.items() if k in SensorSettings.names()}
        if not quarter and sensors and SensorSettings(**sensors).active:
            raise ScenarioError(f"{sorted(sensors)[0]}: the sensor model is the quarter car's, "
                                f"not available for model={settings.model}", "sets", sorted(sensors)[0])
        if self.right_road and settings.model != "full":
            raise ScenarioError("right_road: only the full car (model=full) has a right track", "right_road")
        if self.right_road:
            right = {**self._road_settings(), **self.right_road}
            try:
                known = {spec.name for spec in road_node_specs(right["profile"])} - set(OWNED_PARAMETERS) | {"profile"}
            except ValueError as error:  # an unknown profile
                raise ScenarioError(f"right_road: {error}", "right_road") from None
            for name in self.right_road:
                if name not in known:
                    raise ScenarioError(f"right_road {name}: not a setting of the {right['profile']} road; "
                                        f"known: {', '.join(sorted(known))}", "right_road")
            try:
                pick_road(right.pop("profile"), right)
            except ValueError as error:
                raise ScenarioError(f"right_road: {error}", "right_road") from None

    def _road_settings(self) -> dict:
        return {"profile": self.profile, **self.sets}

    @property
    def model(self) -> str:
        return self.sets.get("model", "quarter")

    @property
    def corners(self) -> tuple[str, ...]:
        return CORNERS[self.model]

    @property
    def tracks(self) -> tuple[str, ...]:
        return TRACKS[self.model]

    def _check_road(self) -> None:
        """The road's --set values and file, checked before any node starts so a bad one is one line."""
        try:
            pick_road(self.profile, self.sets)
        except ValueError as error:
            raise ScenarioError(f"road: {error}", "sets") from None

    @staticmethod
    def node_name(preset: str) -> str:
        """pid -> pid_controller, pi -> pi_controller, passive -> passive_controller."""
        return f"{preset}_controller"

    @property
    def controller_node(self) -> str:
        return self.node_name(self.controller)

    def active_at(self, time_s: float) -> str:
        active = self.controller
        for when, preset in sorted(self.swaps):
            if when <= time_s:
                active = preset
        return self.node_name(active)

    def _routed(self, kind: str) -> dict:
        return {k: v for k, v in self.sets.items() if k in node_parameters()[kind]}

    def controller_spec(self, preset: str, sim_time: dict, corner: str = "") -> NodeSpec:
        """The controller node running `preset`; a --params file overrides its defaults, --set overrides both.

        A user's command gets the run's clock and its node name only: its parameters are its own."""
        if preset == USER_CONTROLLER:
            return NodeSpec("", "", self.node_name(preset), dict(sim_time), command=list(self.controller_command))
        where = {"corner": corner} if corner else {}   # a half or full car: one node per corner
        if corner.startswith("rear"):  # its road ahead is its track's, this much later
            where["wheelbase_delay"] = self.wheelbase_delay()
        name = self.node_name(preset)
        return NodeSpec("quartercar_controller", "controller_node", corner_node_name(name, corner),
                        {**sim_time, "controller": preset, **where, "time_step": self.time_step,
                         **self.corner_model(preset, corner), **self._routed(name)}, list(self.params_files))

    def corner_model(self, preset: str, corner: str) -> dict:
        """A half or full car's corner: the quarter-car parameters (sprung_mass, ..., the stops) its controller
        `preset` declares, as the plant's vehicle values give them for that corner (corner_quarter_car: the wheel's
        static share of the body), except those the run sets for its node itself (a --params section for the node
        or /**, --set): a controller designed on its own corner. {} for the quarter car, whose plant and
        controller share the names."""
        node = corner_node_name(self.node_name(preset), corner)
        names = node_parameters()[self.node_name(preset)] & set(QuarterCarParameters.names())
        names -= set(self._values_of({node}))
        if not corner or not names:
            return {}
        try:
            quarter = corner_quarter_car(VehicleParameters.pick(self._values_of({"plant"})), corner)
        except ValueError:
            return {}  # the plant refuses its values and says why
        return {name: getattr(quarter, name) for name in sorted(names)}

    def controller_values(self, preset: str, corner: str = "") -> dict:
        """The values the controller node running `preset` (on `corner`) gets: its --params sections (its own, /**),
        its corner's model, --set. What an engine without nodes applies (offline.controller_for takes them)."""
        return {**self._values_of({corner_node_name(self.node_name(preset), corner)}),
                **self.corner_model(preset, corner)}

    def nodes(self, lockstep_peers: int = 2, run_id: str = "", autostart: bool = False) -> list[NodeSpec]:
        """Road, the controllers (the initial one and every swap target) and the plant, with their parameters:
        new specs each call. run_id: the plant's (its events carry it); autostart: the plant steps as soon as its
        peers are there instead of on contract.PLANT_START (a run nobody else starts).

        The recorder is recorder()'s."""
        sim_time = {"use_sim_time": self.mode == "lockstep"}
        replay = {"profile": RECORDED, "recording": os.path.abspath(self.road_from)} if self.road_from else {}
        road_sets = self._routed("road")
        if road_sets.get("road_file"):  # the node and the recording's provenance see the same file from anywhere
            road_sets["road_file"] = os.path.abspath(str(road_sets["road_file"]))
        road = {**sim_time, "profile": self.profile, "mode": self.mode, "time_step": self.time_step,
                **road_sets, **replay}
        if self.tracks == ("",):
            roads = [NodeSpec("road_profile", "road_node", "road", road, list(self.params_files))]
        else:  # the full car: one road node per track, the right one with its own settings
            right = dict(self.right_road)
            if right.get("road_file"):
                right["road_file"] = os.path.abspath(str(right["road_file"]))
            roads = [NodeSpec("road_profile", "road_node", f"road_{track}",
                              {**road, "track": track, **(right if track == "right" else {})},
                              list(self.params_files)) for track in self.tracks]
        presets = list(dict.fromkeys([self.controller, *(preset for _, preset in self.swaps)]))
        controllers = [self.controller_spec(p, sim_time, corner) for p in presets for corner in self.corners]
        schedule = ",".join(f"{when!r}:{self.node_name(preset)}" for when, preset in sorted(self.swaps))
        plant = NodeSpec("quartercar_plant", "plant_node", "plant",
                         {"mode": self.mode, "time_step": self.time_step, "duration": self.duration,
                          "autostart": autostart, "startup_timeout": 60.0,
                          "min_state_subscribers": len(controllers) + lockstep_peers - 1,
                          "active_controller": self.controller_node, "switch_schedule": schedule,
                          **self._routed("plant"), **({"run_id": run_id} if run_id else {})},
                         list(self.params_files))
        return [*roads, *controllers, plant]

    def recorder(self, output: str, metadata_json: str = "", stopped_by_engine: bool = False,
                 sim_clock: bool = True) -> NodeSpec:
        """The recorder of this scenario's run, writing `output`: the half and full car's topics too.
        metadata_json: MCAP metadata records to write at its start (an engine may send them on
        contract.RECORDER_METADATA instead); stopped_by_engine: it does not end with the plant's run by itself,
        the engine stops it once its counts say it has every message; sim_clock: its clock follows the run's
        mode (use_sim_time), else the node's default."""
        topics = {} if self.model == "quarter" else {"topics": list(contract.recorded_topic_types(self.corners,
                                                                                                  self.tracks))}
        return NodeSpec("quartercar_recording", "recorder_node", "recorder",
                        {**({"use_sim_time": self.mode == "lockstep"} if sim_clock else {}), "output": output,
                         **topics, **({"metadata_json": metadata_json} if metadata_json else {}),
                         **({"stop_after_run": False} if stopped_by_engine else {})})

    def warnings(self) -> list[str]:
        """What a front end says before the run: sets no node of the run declares, a PID part that dominates."""
        return [*self.unused_set_warnings(), *self.pid_warnings()]

    def pid_warnings(self) -> list[str]:
        """The start-up check of a PID preset on this scenario's quarter car and road
        (quartercar_analysis.pid_check): one line per part that dominates the commanded force."""
        if self.controller == USER_CONTROLLER:
            return []
        cls = interface.controller_class(self.controller)
        if not issubclass(cls, PidController) or self.model != "quarter" or self.road_from:
            return []
        from quartercar_analysis.pid_check import pid_warnings  # noqa: PLC0415 (runs the offline loop)

        values = self.node_values()
        plant = QuarterCarParameters(**{k: v for k, v in values.items() if k in QuarterCarParameters.names()})
        road = pick_road(self.profile, self.sets)
        period = float(values.get("control_period") or self.time_step)
        return pid_warnings(plant, interface.make_parameters(cls, values), period, peak_height(road))

    def node_values(self) -> dict:
        """The values this run's nodes get: its --params files' sections for `/**` or for a node of the run, in
        file order, then --set. What the offline engine, which starts no node, applies."""
        return self._values_of({spec.name for spec in self.nodes()})

    def wheelbase_delay(self) -> float:
        """s, how much later a rear wheel meets its track's road than the front one: the plant's rule on the plant's
        values (-1 if they are not valid: the plant says why)."""
        values = self._values_of({"plant"})
        try:
            return ModelSettings.pick(values).wheelbase_delay(VehicleParameters.pick(values))
        except ValueError:
            return -1.0

    def _values_of(self, names: set[str]) -> dict:
        from quartercar_common.params_file import read_params_file  # noqa: PLC0415

        values = {}
        for path in self.params_files:
            for node, parameters in read_params_file(path).items():
                if node == "/**" or node.lstrip("/") in names:
                    values.update(parameters)
        values.update(self.sets)
        return values

    def describe(self) -> dict:
        """The settings as plain data: the run's provenance record."""
        return dataclasses.asdict(self)


def default_output(scenario: Scenario) -> str:
    """runs/<time>-<label>.mcap, reserved (created empty, exclusively): a run started in the same second, from
    any process, takes the next free -2, -3... and never replaces this one."""
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    os.makedirs("runs", exist_ok=True)
    for n in itertools.count(1):
        path = os.path.join("runs", f"{stamp}-{scenario.label}{'' if n == 1 else f'-{n}'}.mcap")
        try:
            os.close(os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644))
        except FileExistsError:
            continue
        return path
    raise AssertionError("unreachable")
