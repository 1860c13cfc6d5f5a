"""A run as Python sees it (`quartercar.load`, `quartercar.simulate`), and the registry of metrics
(entry-point group ``quartercar.metrics``). No ROS imports.

A metric is a function of a Run that returns its figures by name::

    def bump_energy(run) -> dict[str, float]:
        return {"body_energy_j": float(0.5 * run.parameters["plant"]["sprung_mass"] * np.sum(...))}

registered in its distribution's entry points::

    entry_points={"quartercar.metrics": ["bump_energy = my_metrics:bump_energy"]}

Its keys appear in Run.metrics, `quartercar metrics FILE --json`, the study's CSV and sweeps' rows. Every
metric runs in the order of `metric_functions()` (ours first, then the others' by name) and a later metric's
key replaces an earlier one's value. A figure that is undefined for a run is None (JSON null), never NaN; a
metric gives all its keys even for a short run (the study and sweeps take their columns from one).

A metric may also have a chunk form, for the batched engine's thousands of runs: a function of Runs (runs of one
length, each signal a (runs, steps) array) giving one dict per run, made a metric by `chunked`; the metric of one
run is then its chunk of one, so there is one computation::

    @chunked
    def bump_energy(runs: Runs) -> list[dict]:
        mass = np.array([d.params.sprung_mass for d in runs.data])
        return [{"body_energy_j": e} for e in (0.5 * mass * np.sum(...)).tolist()]

A metric without one still gives its figures in a batch, computed run by run (Runs.runs).
"""
from __future__ import annotations

import functools
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from quartercar_common import registry

GROUP = "quartercar.metrics"
BUILT_IN = "quartercar_analysis"  # the distribution of the built-in metrics (its setup.py)
# The metrics whose keys the study's and sweeps' own tables choose from, in their own order and headers; any other
# registered metric adds all its keys to them.
TABLED_METRICS = ("motion", "run_length", "timing", "topics", "controller")


class MetricError(ValueError):
    """A registered metric failed or gave something other than a mapping of names to values."""


@dataclass
class Run:
    """One run: its metrics and its signals as numpy arrays, index k = step k at t_k."""

    metrics: dict
    t: np.ndarray       # s, the step times t_k = k dt from the run's start, in every mode (docs/metrics.md)
    body: np.ndarray    # m, body displacement x1(t_k)
    wheel: np.ndarray   # m, wheel displacement x2(t_k)
    road: np.ndarray    # m, road height x3(t_k)
    force: np.ndarray   # N, the actuator force applied over the step that ended at t_k
    recording: str | None = None  # the MCAP file, or None when none was asked for
    body_acceleration: np.ndarray | None = None  # m/s^2, x1'' without gravity (the IMU's, or the plant's formula)
    command: np.ndarray | None = None  # N, the force commanded in answer to x_k (NaN where not recorded)
    events: list[dict] = field(default_factory=list)  # the plant's events: started, finished, diverged, ...
    # Every node's parameters at its start, by node name ("plant", "road", "pid_controller", ...) then name.
    parameters: dict[str, dict] = field(default_factory=dict)
    # What the recording holds beyond the signals (quartercar_analysis.recording_metrics.RunData): the plant's
    # parameters in force, the road as an object, a half or full car's whole trajectory, the recorder's counts.
    data: object = field(default=None, repr=False)


@dataclass
class Runs:
    """Runs of one length as one chunk, row i run i: what a metric's chunk form reads.

    trajectory: a Trajectory (quartercar_analysis.offline) whose time_s (steps,) is every run's and whose signals
    are (runs, steps); data: each run's RunData (Run.data: its parameters in force, road, events, ...); runs: each
    Run, which a batch builds only when asked (a metric with no chunk form); recordings: each Run.recording."""

    trajectory: object
    data: Sequence
    runs: Sequence[Run]
    recordings: Sequence[str | None]

    @classmethod
    def of(cls, run: Run) -> Runs:
        """The chunk of one run."""
        t = run.data.trajectory
        signals = {name: np.asarray(value)[None] for name, value in vars(t).items() if name != "time_s"}
        return cls(type(t)(time_s=t.time_s, **signals), [run.data], [run], [run.recording])

    def __len__(self) -> int:
        return len(self.data)


def chunked(chunk_function: Callable[[Runs], list]) -> Callable[[Run], dict]:
    """The metric whose figures chunk_function(runs) gives for each run of a chunk: of one run, its chunk of one."""
    @functools.wraps(chunk_function)
    def metric(run: Run) -> dict:
        return chunk_function(Runs.of(run))[0]
    metric.chunk = chunk_function
    return metric


def run_of(data, recording: str | None = None) -> Run:
    """The Run of a loaded recording (recording_metrics.RunData), its metrics not yet computed."""
    trajectory = data.trajectory
    parameters = {key.removeprefix(PARAMETERS): _decoded(values) for key, values in data.metadata.items()
                  if key.startswith(PARAMETERS)}
    return Run({}, trajectory.time_s, trajectory.body_displacement_m, trajectory.wheel_displacement_m,
               trajectory.road_m, trajectory.force_n, recording, trajectory.body_acceleration_mps2,
               trajectory.command_n, list(data.events), parameters, data)


PARAMETERS = "quartercar.parameters."  # the recorder's metadata record of each node's parameters


def _decoded(record: Mapping) -> dict:
    return {k: json.loads(v) if isinstance(v, str) else v for k, v in record.items()}


def metric_functions() -> dict[str, tuple[Callable, str]]:
    """Every registered metric by name: (function, distribution); ours first, in name order, then the others'."""
    return dict(_metric_functions())


@functools.cache
def _metric_functions() -> dict[str, tuple[Callable, str]]:
    # Once per process, as the registry reads its entry points: a batch computes the metrics of thousands of runs.
    points = registry.registered(GROUP)
    ordered = sorted(points.values(), key=lambda p: (registry.distribution(p) != BUILT_IN, p.name))
    return {p.name: (p.load(), registry.distribution(p)) for p in ordered}


def compute_metrics(run: Run) -> dict:
    """Every registered metric of `run`, merged in order (a later key replaces an earlier one's value)."""
    out = {}
    for name, (function, _) in metric_functions().items():
        out.update(_evaluated(name, function, run))
    return out


def compute_chunk_metrics(runs: Runs) -> list[dict]:
    """compute_metrics of every run of the chunk: a metric's chunk form once, a metric without one run by run."""
    out = [{} for _ in range(len(runs))]
    for name, (function, _) in metric_functions().items():
        chunk = getattr(function, "chunk", None)
        if chunk is None:
            rows = [_evaluated(name, function, run) for run in runs.runs]
        else:
            rows = _evaluated(name, chunk, runs, len(runs))
        for values, row in zip(out, rows):
            values.update(row)
    return out


def _evaluated(name: str, function: Callable, run, rows: int | None = None):
    """function(run), checked: a mapping of names to values; of a chunk (rows runs), a list of as many."""
    try:
        values = function(run)
    except Exception as error:  # a user's metric: say which one failed, in one line
        raise MetricError(f"metric {name!r} failed: {type(error).__name__}: {error}") from error
    if rows is not None:
        if not isinstance(values, Sequence) or len(values) != rows:
            raise MetricError(f"metric {name!r}'s chunk form must return a list of {rows} dicts, one per run, got "
                              f"{type(values).__name__}")
        return [_mapping(name, row) for row in values]
    return _mapping(name, values)


def _mapping(name: str, values) -> Mapping:
    if not isinstance(values, Mapping) or not all(map(str.__instancecheck__, values)):
        raise MetricError(f"metric {name!r} must return a dict of names to values, got {type(values).__name__}")
    return values


@functools.cache
def metric_keys() -> dict[str, tuple[str, ...]]:
    """The keys of the figures each registered metric gives (not those whose value is a mapping, such as
    recorded_fraction's per topic), by metric, read off a short run at rest (see the module's note)."""
    from quartercar_analysis.recording_metrics import at_rest  # noqa: PLC0415 - it imports this module

    run = run_of(at_rest())
    out = {}
    for name, (function, _) in metric_functions().items():
        out[name] = tuple(k for k, v in _evaluated(name, function, run).items() if not isinstance(v, Mapping))
    return out


def added_metric_keys() -> list[str]:
    """The keys of every registered metric but the tabled ones (ours or another distribution's, added later):
    the study's and sweeps' extra columns."""
    return list(dict.fromkeys(k for name, keys in metric_keys().items() if name not in TABLED_METRICS for k in keys))
