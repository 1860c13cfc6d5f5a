"""Metrics from a recording alone: the MCAP file carries the trajectory (stamped
topics) and the provenance (node parameters) needed to compute them.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from quartercar_analysis.corner_metrics import KEYS as CORNER_KEYS
from quartercar_analysis.corner_metrics import corner_metrics, linear_peak_tire_forces
from quartercar_analysis.metrics import STEP_METRICS, loop_health, run_metrics_rows
from quartercar_analysis.offline import Trajectory
from quartercar_analysis.parameters_in_force import (
    PARAMETER_CHANGES,
    first_sample_in_force,
    node_changes,
    parameter_timeline,
    per_sample,
)
from quartercar_analysis.run import Runs, chunked, compute_metrics, run_of
from quartercar_analysis.vehicle_metrics import vehicle_metrics
from quartercar_analysis.vehicle_offline import VehicleTrajectory
from quartercar_common import contract
from quartercar_plant.corner import suspension_forces
from quartercar_plant.model import STANDARD_GRAVITY, QuarterCarParameters
from quartercar_plant.sensors import publishes_true_state
from quartercar_plant.stepping import LoopSettings
from quartercar_plant.vehicles import (
    BODY_COORDINATES,
    CORNERS,
    VehicleParameters,
    body_acceleration,
    corner_layout,
    quarter_layout,
)
from quartercar_recording.loss import COUNTS_RECORD, FOREIGN_RECORD, recorded_fractions
from quartercar_recording.reader import read_recording
from road_profile.roads import RECORDED, parameter_values, pick_road

STATES, IMU, ROAD = contract.PLANT_JOINT_STATES, contract.PLANT_IMU, contract.PLANT_ROAD
TRUE_STATES = contract.PLANT_TRUE_JOINT_STATES  # only from a plant with an actuator or sensor model
EVENTS = contract.PLANT_EVENTS


@dataclass
class RunData:
    path: str
    trajectory: Trajectory
    params: QuarterCarParameters
    road: object | None  # the road (road_profile.roads) as its node built it; None if it cannot be rebuilt
    scenario: dict
    events: list[dict] = field(default_factory=list)
    complete: bool = True
    warnings: list[str] = field(default_factory=list)
    message_counts: dict = field(default_factory=dict)
    metadata: dict = field(default_factory=dict)
    # A half or full car: the whole run; `trajectory` is then its first corner seen as a quarter car.
    vehicle: VehicleTrajectory | None = None
    vehicle_params: VehicleParameters | None = None
    # A quarter car whose plant parameters changed during the run: [(first sample, parameters in force from it)];
    # empty: `params` throughout.
    params_in_force: list = field(default_factory=list)
    # The controller's compute time per force (s) of a run with no recording to hold them (/actuator/compute_time).
    compute_times_s: np.ndarray | None = None

    @property
    def finished(self) -> dict:
        return next((e for e in reversed(self.events) if e.get("event") == "finished"), {})


def _decoded(record: dict[str, str]) -> dict:
    return {k: json.loads(v) for k, v in record.items()}


def _settings(cls, values: dict, **extra):
    names = set(cls.names())
    return cls(**{k: v for k, v in values.items() if k in names}, **extra)


def _common_steps(states: dict, *others: dict) -> int:
    """The steps that every topic given (and present) holds: a file cut short by a crash can end with a
    step's state but not its IMU or road message, because a chunk closes between two messages."""
    return min([len(states["stamp_s"])] + [len(topic["stamp_s"]) for topic in others if topic])


def _run_time_s(stamp_s: np.ndarray, events: list[dict], plant_values: dict,
                started_s: float | None) -> np.ndarray:
    """The plant's step times from its run's start, t_k = k dt, as a lockstep run's and the offline engine's.

    The start is the stamp of the plant's step 0. A lockstep run stamps step k with sim time k dt, so it is 0.
    A realtime run stamps step k with its schedule, the wall-clock time of step 0 plus k dt: that is the first
    recorded stamp, unless the recorder missed the first steps (it joined late); the plant publishes its
    'started' event just before step 0, so the steps between that event's publish time and the first stamp
    are the ones missed. The step index is the stamp's offset in steps, which keeps the precision that an
    epoch stamp's float lacks.
    """
    started = next((e for e in events if e.get("event") == "started"), {})
    mode = started.get("mode", plant_values.get("mode"))
    time_step = float(started.get("time_step", plant_values.get("time_step", 0.0)))
    dt_s = round(time_step * 1e9) * 1e-9  # the plant's step in whole ns, as it stamps
    origin_s = 0.0
    if mode != "lockstep" and stamp_s.size:
        missed = 0 if started_s is None or dt_s <= 0 else max(0, round((stamp_s[0] - started_s) / dt_s))
        origin_s = stamp_s[0] - missed * dt_s
    offset_s = stamp_s - origin_s
    if dt_s <= 0 or not stamp_s.size:
        return offset_s
    steps = np.rint(offset_s / dt_s)
    on_grid = np.max(np.abs(offset_s - steps * dt_s)) <= 0.25 * dt_s
    return steps * dt_s if on_grid else offset_s


def _events(rec) -> tuple[list[dict], float | None]:
    """The plant's events, and the publish time (s) of its 'started' event, if recorded."""
    topic = rec.topics.get(EVENTS, {})
    events = [json.loads(s) for s in topic.get("data", [])]
    started = next((i for i, e in enumerate(events) if e.get("event") == "started"), None)
    times = topic.get("publish_time_ns")
    started_s = None if started is None or times is None or len(times) <= started else float(times[started]) * 1e-9
    return events, started_s


def _plant_timeline(path: str, rec, start, states: dict, n: int) -> tuple[list, list[str]]:
    """The plant's parameters in force at each of the first n samples (parameters_in_force.py) from `start` and
    the recorded live changes of the plant's `start`-class parameters, and a warning per change not placed."""
    changes = [c for c in node_changes(rec.topics.get(PARAMETER_CHANGES, {}).get("data", []))
               if c.name in type(start).names()]
    if not changes:
        return [(0, start)], []
    # Read only for a run with changes to place: one more message a step.
    clock = read_recording(path, topics=(contract.CLOCK,)).topics.get(contract.CLOCK, {})
    publish_s = states["publish_time_ns"][:n] * 1e-9 if "publish_time_ns" in states else np.zeros(0)
    clock_publish_s = clock["publish_time_ns"] * 1e-9 if "publish_time_ns" in clock else np.zeros(0)
    placed, warnings = [], []
    for change in changes:
        index = first_sample_in_force(change.stamp_s, states["stamp_s"][:n], publish_s, clock.get("clock_s", ()),
                                      clock_publish_s)
        if index is None:
            warnings.append(f"{path}: the plant's {change.name} changed to {change.value!r} at {change.stamp_s:.6f} s "
                            f"on a clock the samples are not on: its metrics use the value before it")
        else:
            placed.append((index, change.name, change.value))
    try:
        return parameter_timeline(start, placed), warnings
    except ValueError as error:
        return [(0, start)], [*warnings, f"{path}: a recorded change of the plant's parameters is refused ({error}): "
                                         f"its metrics use the parameters at the start"]


def _vehicle_trajectory(path: str, model: str, params: VehicleParameters, states: dict, imu: dict,
                        road: dict, time_s: np.ndarray) -> VehicleTrajectory:
    """Columns by joint name; pitch and roll accelerations from the plant's own equations."""
    n = _common_steps(states, imu, road)
    names = list(states["name"])
    corners = CORNERS[model]

    def columns(table, joints):
        try:
            return table[:n, [names.index(j) for j in joints]]
        except ValueError:
            raise ValueError(f"{path}: {STATES} lacks the {model} car's joints {', '.join(joints)}") from None

    body = BODY_COORDINATES[model]
    over, wheels = [f"body_{c}" for c in corners], [f"wheel_{c}" for c in corners]
    position, velocity, effort = states["position"], states["velocity"], states["effort"]
    y, dy = columns(position, over), columns(velocity, over)
    z, dz = columns(position, wheels), columns(velocity, wheels)
    force = columns(effort, over)
    layout = corner_layout(model, params)
    acceleration = body_acceleration(layout, y, dy, z, dz, force)
    if imu:  # the heave acceleration as the plant's IMU reported it
        acceleration[:, 0] = imu["linear_acceleration"][:n, 2] - STANDARD_GRAVITY
    roads = road["position"][:n, :len(corners)] if road else np.zeros((n, len(corners)))
    return VehicleTrajectory(model, time_s[:n], columns(position, body), columns(velocity, body),
                             acceleration, y, dy, acceleration @ layout.geometry.T, z, dz, force, roads)


def load_run(path: str) -> RunData:
    # only what metrics use: decoding the other topics would be most of the time
    rec = read_recording(path, topics=(STATES, TRUE_STATES, IMU, ROAD, EVENTS, PARAMETER_CHANGES))
    for topic in rec.undecoded:  # only their times were read: as if absent (a warning says why)
        rec.topics.pop(topic)
    states = rec.topics.get(STATES)
    if states is None or len(states["stamp_s"]) == 0:
        # A damaged file says why (the topic's own warning, else the first), anything else is not a run of ours.
        own = [w for w in rec.warnings if w.startswith(STATES) and "statistics say" not in w]
        why = (own + rec.warnings + [""])[0]
        raise ValueError(f"{path}: no readable {STATES} messages ({why.removeprefix(path + ': ')})" if why else
                         f"{path}: no {STATES} messages: not a quartercar run")
    plant_values = _decoded(rec.metadata.get("quartercar.parameters.plant", {}))
    model = plant_values.get("model", "quarter")
    events, started_s = _events(rec)
    if model != "quarter":
        return _load_vehicle_run(path, rec, model, plant_values, events, started_s)
    imu = rec.topics.get(IMU, {})
    road = rec.topics.get(ROAD, {})
    n = _common_steps(states, imu, road)
    meta = rec.metadata
    params = _settings(QuarterCarParameters, plant_values)
    accel = imu["linear_acceleration"][:n, 2] - STANDARD_GRAVITY if imu else np.full(n, np.nan)
    x3 = road["position"][:n, 0] if road else np.zeros(n)
    command = np.full(n, np.nan)
    truth = rec.topics.get(TRUE_STATES)
    if truth is not None and len(truth["stamp_s"]):
        # The published state was the sensors' view and its effort the command: metrics use the truth,
        # and the body acceleration the plant's own formula on it (the IMU was measured too).
        n = min(n, len(truth["stamp_s"]))
        # effort at t_k+1 is the command accepted in answer to x_k (the last one has no readback)
        command = np.append(states["effort"][1:n, 0], np.nan)
        states, accel, x3 = truth, None, x3[:n]
    position, velocity, effort = states["position"][:n], states["velocity"][:n], states["effort"][:n]
    timeline, warnings = _plant_timeline(path, rec, params, states, n)
    if accel is None:
        ks, cs, mb = (per_sample(timeline, n, name) for name in ("suspension_stiffness", "suspension_damping",
                                                                   "sprung_mass"))
        accel = (-ks * (position[:, 0] - position[:, 1]) - cs * (velocity[:, 0] - velocity[:, 1])
                 + effort[:, 0]) / mb
        if params.nonlinear:  # the stops and the rebound damping in the suspension's force (corner.py)
            accel = suspension_forces(quarter_layout(params), position[:, 0] - position[:, 1],
                                      velocity[:, 0] - velocity[:, 1], effort[:, 0]) / params.sprung_mass
    time_s = _run_time_s(states["stamp_s"][:n], events, plant_values, started_s)
    trajectory = Trajectory(time_s, position[:, 0], position[:, 1], velocity[:, 0], velocity[:, 1],
                            accel, effort[:, 0], command, x3)
    road_settings = _road_settings(meta)
    scenario = _decoded(meta.get("quartercar.scenario", {}))
    return RunData(path, trajectory, params, road_settings, scenario, events, rec.complete,
                   [*rec.warnings, *warnings], dict(rec.message_counts), meta,
                   params_in_force=timeline if len(timeline) > 1 else [])


def _road_settings(meta: dict, node: str = "road"):
    """The run's road from its node's recorded parameters; None without them, or for a road that cannot be
    built again here (a road file since moved, a road whose distribution is not installed): no step metrics."""
    road_values = _decoded(meta.get(f"quartercar.parameters.{node}", {}))
    if road_values.get("profile") == RECORDED:  # a replayed road keeps its source's shape
        road_values = _decoded(meta.get("quartercar.road_source", {})) or {}
        road_values.pop("recording", None)
    if not road_values:
        return None
    try:
        return pick_road(road_values.get("profile", "step"), road_values)
    except (ValueError, LookupError):
        return None


def _load_vehicle_run(path: str, rec, model: str, plant_values: dict, events: list[dict],
                      started_s: float | None) -> RunData:
    if model not in CORNERS:
        raise ValueError(f"{path}: unknown plant model {model!r}")
    vehicle_params = _settings(VehicleParameters, plant_values)
    truth = rec.topics.get(TRUE_STATES)
    # With an actuator model the published effort is the command: the truth has the applied forces.
    states = truth if truth is not None and len(truth["stamp_s"]) else rec.topics[STATES]
    vehicle = _vehicle_trajectory(path, model, vehicle_params, states, rec.topics.get(IMU, {}),
                                  rec.topics.get(ROAD, {}), _run_time_s(states["stamp_s"], events, plant_values,
                                                                        started_s))
    first = vehicle.corners[0]
    meta = rec.metadata
    # The road settings (for step metrics) of the one road, or of the left track of a full car.
    road_settings = _road_settings(meta, "road" if "quartercar.parameters.road" in meta else "road_left")
    scenario = _decoded(meta.get("quartercar.scenario", {}))
    changed = sorted({c.name for c in node_changes(rec.topics.get(PARAMETER_CHANGES, {}).get("data", []))
                      if c.name in VehicleParameters.names()})
    # Not yet followed for a half or full car: say so rather than give figures for parameters no longer in force.
    warnings = [f"{path}: the plant's {', '.join(changed)} changed during the run: the {model} car's metrics use "
                f"the values at its start"] if changed else []
    return RunData(path, vehicle.corner(first), vehicle_params.quarter_car(first.split("_")[0]), road_settings,
                   scenario, events, rec.complete, [*rec.warnings, *warnings], dict(rec.message_counts), meta,
                   vehicle=vehicle, vehicle_params=vehicle_params)


def metrics_of(data: RunData) -> dict:
    """Every registered metric of the loaded run (quartercar_analysis.run)."""
    return compute_metrics(run_of(data, data.path))


# The built-in metrics (entry points quartercar.metrics in setup.py): each a function of a Run (run.py), with its
# chunk form.
@chunked
def motion(runs: Runs) -> list[dict]:
    """The body's response, ride comfort, suspension travel, tire and actuator force, and the validity flags;
    a half or full car's body motion and corners too. A diverged run's response figures are None."""
    out: list = [None] * len(runs)
    for i, data in enumerate(runs.data):
        if data.vehicle is not None:
            out[i] = {"model": data.vehicle.model, **vehicle_metrics(data.vehicle, data.vehicle_params, data.road)}
    quarter = [i for i, o in enumerate(out) if o is None]
    if quarter:
        t, data = runs.trajectory, [runs.data[i] for i in quarter]
        rows = slice(None) if len(quarter) == len(runs) else quarter
        signals = (t.body_displacement_m, t.wheel_displacement_m, t.body_acceleration_mps2, t.force_n, t.road_m)
        for i, values in zip(quarter, run_metrics_rows(t.time_s, *(a[rows] for a in signals), [d.params for d in data],
                                                       [d.road for d in data], **_tire_in_force(data))):
            out[i] = values
    for o, data, corner in zip(out, runs.data, nonlinear_corners(runs)):
        o.update(corner)
        diverged = next((e for e in data.events if e.get("event") == "diverged"), None)
        o["diverged"] = diverged is not None
        if diverged:  # response figures of an unstable loop mean nothing: say so instead
            o.update(dict.fromkeys((*STEP_METRICS, "steady_amplitude_ratio")), divergence=diverged.get("message"))
    return out


def nonlinear_corner(data: RunData) -> dict:
    """The nonlinear corner's figures (corner_metrics.py): airborne time, tire and stop forces, stop contacts."""
    time_step = _time_step(data)
    vehicle = data.vehicle
    if vehicle is not None:
        return corner_metrics(corner_layout(vehicle.model, data.vehicle_params), np.hstack([
            vehicle.body_position, vehicle.body_velocity, vehicle.wheel_displacement_m, vehicle.wheel_velocity_mps]),
            vehicle.force_n, vehicle.road_m, time_step)
    t = data.trajectory
    return corner_metrics(quarter_layout(data.params), np.column_stack([
        t.body_displacement_m, t.body_velocity_mps, t.wheel_displacement_m, t.wheel_velocity_mps]),
        t.force_n[:, None], t.road_m[:, None], time_step)


def nonlinear_corners(runs: Runs) -> list[dict]:
    """nonlinear_corner of each run of the chunk: the linear quarter cars' together (corner_metrics'
    linear_peak_tire_forces along the runs), any other run alone."""
    out = [None] * len(runs)
    linear: dict[float, list[int]] = {}
    for i, data in enumerate(runs.data):
        if data.vehicle is None and not data.params.nonlinear and runs.trajectory.time_s.size > 1:
            linear.setdefault(_time_step(data), []).append(i)
        else:
            out[i] = nonlinear_corner(data)
    t = runs.trajectory
    for time_step, rows in linear.items():
        params = [runs.data[i].params for i in rows]
        tires = SimpleNamespace(**{name: np.array([[[getattr(p, field)]] for p in params]) for name, field in (
            ("static_tire_load", "static_tire_load_n"), ("tire_stiffness", "tire_stiffness"),
            ("tire_damping", "tire_damping"), ("tire_lift_off", "tire_lift_off"))})
        picked = slice(None) if len(rows) == len(runs) else rows
        wheel, rate, road = (a[picked, :, None] for a in (t.wheel_displacement_m, t.wheel_velocity_mps, t.road_m))
        for i, peak in zip(rows, linear_peak_tire_forces(tires, wheel, rate, road, time_step).tolist()):
            out[i] = {**dict.fromkeys(CORNER_KEYS), "peak_tire_force_n": peak}
    return out


def _time_step(data: RunData) -> float:
    started = next((e for e in data.events if e.get("event") == "started"), {})
    return float(started.get("time_step", data.scenario.get("time_step", 1e-3)))


@chunked
def run_length(runs: Runs) -> list[dict]:
    """steps (recorded), sim_time_s (the plant's steps times the time step) and wall_time_s."""
    steps = int(runs.trajectory.time_s.size)
    return [{"steps": steps,
             "sim_time_s": float(data.finished.get("steps", steps)) * float(data.scenario.get("time_step", 1e-3)),
             "wall_time_s": data.finished.get("wall_time_s")} for data in runs.data]


@chunked
def timing(runs: Runs) -> list[dict]:
    """The loop's health as the plant reported it at the end (metrics.loop_health), and the foreign messages."""
    return [{**loop_health(data.finished), "foreign_messages": foreign_messages(data)} for data in runs.data]


@chunked
def topics(runs: Runs) -> list[dict]:
    """recorded_fraction: per topic, the share of its messages in the file."""
    return [{"recorded_fraction": recorded_fraction(data)} for data in runs.data]


def at_rest(steps: int = 2, time_step: float = 1e-3) -> RunData:
    """A quarter car run at rest on the step road, a few steps long: what metric_keys() reads the keys off."""
    zeros = np.zeros(steps)
    trajectory = Trajectory(np.arange(steps) * time_step, *(zeros,) * 8)
    plant, road = QuarterCarParameters(), pick_road("step", {})
    parameters = {"plant": {**plant.as_dict(), **LoopSettings(time_step=time_step).as_dict()},
                  "road": {"profile": "step", **parameter_values(road), "mode": "lockstep", "time_step": time_step}}
    metadata = {f"quartercar.parameters.{node}": {k: json.dumps(v) for k, v in values.items()}
                for node, values in parameters.items()}
    return RunData("", trajectory, plant, road, {"time_step": time_step}, metadata=metadata)


def _tire_in_force(runs: list[RunData]) -> dict:
    """run_metrics_rows' per-sample tire stiffness and static tire load (runs, samples), for a chunk with a run whose
    plant parameters changed."""
    if not any(data.params_in_force for data in runs):
        return {}
    n = runs[0].trajectory.time_s.size
    return {name: np.array([per_sample(data.params_in_force or [(0, data.params)], n, name) for data in runs])
            for name in ("tire_stiffness", "static_tire_load_n")}


def foreign_messages(run: RunData) -> int:
    """Messages from publishers not of the run, dropped by the plant (its answers) and the recorder (every
    recorded topic and its metadata); 0 where nothing counted them (a recording from before the count)."""
    recorder = run.metadata.get(FOREIGN_RECORD, {})
    return int(run.finished.get("foreign_messages") or 0) + sum(int(n) for n in recorder.values())


def recorded_fraction(run: RunData) -> dict[str, float | None]:
    """Per topic, the share of its messages that are in the file (None: cannot be told); the recorder's own
    counts where it wrote them, else the plant's topics against the run's steps. A file without the plant's
    end-of-run summary (a recorder that stopped receiving) holds them to the steps its duration asks for."""
    if not (run.metadata.get(COUNTS_RECORD) or run.message_counts):
        return {}  # nothing counted: no recording
    plant = _decoded(run.metadata.get("quartercar.parameters.plant", {}))
    steps = run.finished.get("steps")
    if steps is None and plant.get("duration") and plant.get("time_step"):
        steps = LoopSettings(duration=float(plant["duration"]), time_step=float(plant["time_step"])).step_count()
    mode = run.finished.get("mode", plant.get("mode"))
    per_step = (STATES, IMU, ROAD, *((TRUE_STATES,) if publishes_true_state(plant) else ()),
                *((contract.CLOCK,) if mode == "lockstep" else ()))
    record = run.metadata.get(COUNTS_RECORD) or {
        topic: json.dumps({"received": run.message_counts.get(topic, 0), "lost": None}) for topic in per_step
        if topic in run.message_counts}
    return recorded_fractions(record, steps, per_step)


def recording_metrics(path: str) -> dict:
    return metrics_of(load_run(path))
