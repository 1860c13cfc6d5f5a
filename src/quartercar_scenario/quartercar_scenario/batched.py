"""The batched engine: many designs of one scenario, stepped together, each with its registered metrics.

A design is a dict of settings (any --set name a node of the run declares: the car's parameters, the controller's
gains, the road's seed, ...) over the scenario's own. Every design runs the offline engine's step sequence
(`quartercar simulate --engine offline`, stopped where it diverges): the built-in passive, PID, hook and LQR
controllers in the compiled loop of batched_kernel.py, in chunks of designs whose samples take at most
CHUNK_BYTES; any other design (another controller, the sensor model, the nonlinear corner: tire lift-off, stops,
rebound damping) design by design on the plant's own engine, exact and slower. So do all designs of a process's
first small batches (COMPILED_LOOP_CAR_STEPS), which would not pay for loading numba.
Each design's metrics are the registered ones (quartercar_analysis.run), computed once over each chunk as it ends
(compute_chunk_metrics), so memory stays bounded whatever the number of designs.
"""
from __future__ import annotations

import copy
import functools
import importlib
import math
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from quartercar_analysis.offline import Trajectory, run_direct
from quartercar_analysis.recording_metrics import RunData
from quartercar_analysis.run import Run, Runs, compute_chunk_metrics
from quartercar_common import contract
from quartercar_common.settings import Settings
from quartercar_controller import interface
from quartercar_controller.lqr import Lqr, LqrController
from quartercar_controller.passive import PassiveController
from quartercar_controller.pid import PidController
from quartercar_controller.skyhook import GroundhookController, HybridController, SkyhookController
from quartercar_plant.actuator import ActuatorSettings
from quartercar_plant.model import QuarterCarParameters, discretize
from quartercar_plant.sensors import SensorSettings
from quartercar_plant.stepping import LoopSettings
from quartercar_plant.vehicles import QuarterCarPlant
from quartercar_scenario import batched_layout as layout
from quartercar_scenario import scenario as scenarios
from quartercar_scenario.offline import check_offline, controller_for, outcome_of
from quartercar_scenario.offline_recording import fields_of, node_parameter_makers
from quartercar_scenario.scenario import Scenario, ScenarioError, check_set_name
from road_profile.preview import PreviewSettings
from road_profile.roads import parameter_values, pick_road, road_height
from road_profile.sampling import BlockSampler

# The samples of one chunk of designs, kept until its metrics are computed; one buffer for every chunk of a run, so
# its pages are touched once (a fresh buffer per chunk costs its page faults each time). The metrics pass over a
# chunk's samples some fifty times: a chunk that stays in the caches is faster than a larger one.
CHUNK_BYTES = 4 * 2**20
HOOK_LAWS = (HybridController.desired_force, SkyhookController.desired_force, GroundhookController.desired_force)


@dataclass
class DesignResult:
    """One design's outcome: its own settings, every registered metric, and its Run if trajectories were asked."""

    settings: dict
    metrics: dict
    run: Run | None = None


@dataclass(frozen=True)
class Design:
    """One design resolved: the settings objects the offline engine would build from its values."""

    settings: dict
    values: dict
    params: QuarterCarParameters
    loop: LoopSettings
    actuator: ActuatorSettings
    sensors: SensorSettings
    road_key: tuple
    controller: object  # interface.Hosted

    @property
    def batched(self) -> bool:
        """Whether the compiled loop steps it: a linear corner (the nonlinear one's mode changes are the plant's,
        design by design), no sensor model, a built-in controller it has the update law of."""
        return not (self.params.nonlinear or self.sensors.active) and _kind(self.controller) is not None


def _kind(hosted) -> int | None:
    """The compiled loop's form of the controller's update law; None for any other (a subclass that changes a
    built-in's law included), which then runs design by design."""
    c = type(hosted.controller)
    if issubclass(c, PidController) and (c.command, c.update) == (PidController.command, PidController.update):
        return layout.KIND_PID
    hook = (HybridController.command, HybridController.update)
    if issubclass(c, HybridController) and (c.command, c.update) == hook and c.desired_force in HOOK_LAWS:
        return layout.KIND_HOOK
    if c is Lqr and type(hosted.controller.core) is LqrController:
        return layout.KIND_LQR
    if issubclass(c, PassiveController) and c.command is PassiveController.command:
        return layout.KIND_PASSIVE
    return None


def _gains(hosted) -> list[float]:
    """The controller's row of the kernel's gains (batched_kernel's layouts)."""
    c = hosted.controller
    if isinstance(c, PidController):
        s = c.settings
        return [s.kp, s.ki, s.kd, s.derivative_filter, s.output_limit, layout.ANTI_WINDUP[s.anti_windup],
                s.back_calculation_gain, layout.MEASUREMENT[s.measurement], s.setpoint, c.time_step]
    if isinstance(c, HybridController):
        s = c.settings
        form = ("hybrid", "skyhook", "groundhook")[HOOK_LAWS.index(type(c).desired_force)]
        return [layout.HOOK_FORM[form], getattr(s, "sky_damping", 0.0), getattr(s, "ground_damping", 0.0),
                getattr(s, "blend", 0.0), float(s.semi_active), s.semi_active_max_damping, s.output_limit]
    if isinstance(c, Lqr):
        return [*map(float, c.core.gain), c.core.settings.output_limit]
    return [c.parameters.constant_force]


class Batch:
    """The designs of one scenario, checked and resolved before anything runs (ScenarioError naming a setting)."""

    def __init__(self, scenario: Scenario, designs: Sequence[dict]):
        check_offline(scenario)
        self.scenario = scenario
        self.base = scenario.node_values()
        self.steps = int(round(scenario.duration / scenario.time_step))
        self.dt_ns = round(scenario.time_step * 1e9)
        declared = set().union(*(scenarios.node_parameters().get(node, ()) for node in scenario.run_nodes()))
        for name in dict.fromkeys(k for design in designs for k in design):
            check_set_name(name)
            if name not in declared:
                raise ScenarioError(f"{name}: no node of this run declares it (its nodes: "
                                    f"{', '.join(scenario.run_nodes())})", "sets", name)
        self.road_names = set(parameter_values(pick_road(scenario.profile, self.base)))
        self._controller_names = {spec.name for spec in interface.parameter_specs(
            interface.controller_class(scenario.controller))} | {"control_period"}
        self._base_settings = None
        base = self._resolve({})
        self._base_settings = {QuarterCarParameters: base.params, LoopSettings: base.loop,
                               ActuatorSettings: base.actuator, SensorSettings: base.sensors}
        with threadpool_limits(1, "blas"):  # see run
            self.designs = [self._resolve(dict(design)) for design in designs]
        self._roads: dict[tuple, int] = {}
        self._description = scenario.describe()

    def _resolve(self, design: dict) -> Design:
        values = {**self.base, **design}
        scenario = self.scenario

        def settings(cls, extra=()):  # the scenario's own unless the design changes one of them
            if self._base_settings is None or (cls.__post_init__ is not Settings.__post_init__
                                               and _names(cls).intersection(design)):
                return cls.pick({**values, **dict(extra)})  # rules across its fields: made anew
            return _varied(self._base_settings[cls], design)
        try:
            return Design(design, values, settings(QuarterCarParameters),
                          settings(LoopSettings, (("time_step", scenario.time_step), ("duration", scenario.duration))),
                          settings(ActuatorSettings), settings(SensorSettings),
                          tuple(sorted((k, v) for k, v in values.items() if k in self.road_names)),
                          self._controller(values))
        except ScenarioError:
            raise
        except ValueError as error:
            raise ScenarioError(f"design {design}: {error}", "designs") from None

    def _controller(self, values: dict):
        """The controller as its node would host it, made once per distinct set of its own settings (an LQR solves
        its Riccati equation once per model and weights)."""
        scenario = self.scenario
        own = tuple(sorted((k, v) for k, v in values.items() if k in self._controller_names))
        try:
            return _controller(scenario.controller, own, scenario.time_step)
        except TypeError:  # a value that does not hash (a list from a params file): no sharing
            return controller_for(scenario.controller, values, scenario.time_step)

    # running ---------------------------------------------------------------
    def run(self, trajectories: bool = False, on_design: Callable[[DesignResult], None] = lambda _result: None
            ) -> list[DesignResult]:
        """Every design's result, in the designs' order; on_design sees each as it is done (a progress bar)."""
        results: list[DesignResult | None] = [None] * len(self.designs)
        batched = [i for i, d in enumerate(self.designs) if d.batched]
        standing_in = not _compiled_loop_pays(len(batched) * self.steps)
        if standing_in:
            batched = []  # the plant's own engine, below: the same numbers
        per_chunk = max(1, CHUNK_BYTES // (8 * layout.COLUMNS * max(self.steps, 1)))
        shape = (min(per_chunk, len(batched)), layout.COLUMNS, self.steps)
        _reuse_freed_memory(max(CHUNK_BYTES, 8 * math.prod(shape)))
        buffer = np.empty(shape)
        # One BLAS thread: the designs' 8 x 8 matrix exponentials (an LQR's Riccati equation) and the metrics' 4 x 4
        # products are too small for threads to share, and on a busy machine their waits are most of the time.
        with threadpool_limits(1, "blas"):
            for start in range(0, len(batched), per_chunk):
                chunk = batched[start:start + per_chunk]
                for i, result in zip(chunk, self._run_chunk([self.designs[i] for i in chunk], buffer, trajectories)):
                    results[i] = result
                    on_design(result)
        for i, design in enumerate(self.designs):
            if results[i] is None:
                results[i] = self._run_alone(design, trajectories, timed=not (standing_in and design.batched))
                on_design(results[i])
        return results

    def _road(self, key: tuple) -> np.ndarray:
        return _road_samples(self.scenario.profile, key, self.dt_ns, self.steps)

    def _run_chunk(self, designs: list[Design], buffer: np.ndarray, trajectories: bool) -> list[DesignResult]:
        n, steps, dt = len(designs), self.steps, self.scenario.time_step
        keys = list(dict.fromkeys(d.road_key for d in designs))
        roads = np.array([self._road(key) for key in keys])
        road_of = np.array([keys.index(d.road_key) for d in designs], dtype=np.int64)
        rows = np.array([_rows(d.params, dt) for d in designs])
        car = np.array([[d.params.sprung_mass, d.params.unsprung_mass, d.params.suspension_stiffness,
                         d.params.suspension_damping, d.params.tire_damping, float(d.actuator.active)]
                        for d in designs])
        kind = np.array([_kind(d.controller) for d in designs], dtype=np.int64)
        gains = np.zeros((n, layout.GAIN_COLUMNS))
        for row, d in zip(gains, designs):
            values = _gains(d.controller)
            row[:len(values)] = values
        period_ns = np.array([round(float(d.values.get("control_period", 0.0)) * 1e9) for d in designs],
                             dtype=np.int64)
        actuator = np.array([[_decay(d.actuator, dt), d.actuator.actuator_time_constant, d.actuator.actuator_rate_limit,
                              d.loop.actuator_force_limit] for d in designs])
        loop = np.array([[d.loop.divergence_limit, float(d.controller.needs_road)] for d in designs])
        out = buffer[:n]
        counts = np.zeros((n, 3), dtype=np.int64)
        final = np.zeros((n, 2))
        started = time.monotonic()
        with np.errstate(all="ignore"):
            compiled_loop().run_designs(rows, car, kind, gains, period_ns, actuator, loop, roads, road_of, self.dt_ns,
                                        dt, steps, out, counts, final)
        wall_s = (time.monotonic() - started) / n
        time_s = np.arange(steps) * (self.dt_ns * 1e-9)  # as a recording's loader gives the step times
        events = [_events(d, int(ran), int(rejected), int(clamped), wall_s, body, wheel, self.steps)
                  for d, (ran, rejected, clamped), (body, wheel) in zip(designs, counts.tolist(), final.tolist())]
        results: list[DesignResult | None] = [None] * n
        lengths: dict[int, list[int]] = {}
        for i, ran in enumerate(counts[:, 0].tolist()):
            lengths.setdefault(ran, []).append(i)
        for ran, rows in lengths.items():  # a chunk of metrics per length: the designs that diverged apart
            # the buffer serves the next chunk: a Run that is returned keeps copies
            signals = out[:n, :, :ran] if len(rows) == n else out[rows, :, :ran]
            if trajectories:
                signals = signals.copy()
            chunk = Trajectory(time_s[:ran].copy(), *(signals[:, c] for c in range(layout.COLUMNS)))
            for i, result in zip(rows, self._results([designs[i] for i in rows], chunk, [events[i] for i in rows],
                                                     trajectories)):
                results[i] = result
        return results

    def _run_alone(self, design: Design, trajectories: bool, timed: bool = True) -> DesignResult:
        """The design on the plant's own engine; untimed (no controller compute times, as the compiled loop gives
        none) where it stands in for the compiled loop, so a design's figures do not depend on which ran it."""
        trajectory, events, compute_times_s = run_exact(design, self.scenario, self._road_object(design))
        return self._result(design, trajectory, events, trajectories, compute_times_s if timed else None)

    def _road_object(self, design: Design):
        return _road_object(self.scenario.profile, design.road_key)

    def _result(self, design: Design, trajectory: Trajectory, events: list[dict], trajectories: bool,
                compute_times_s: np.ndarray | None = None) -> DesignResult:
        signals = {name: np.asarray(value)[None] for name, value in vars(trajectory).items() if name != "time_s"}
        return self._results([design], Trajectory(time_s=trajectory.time_s, **signals), [events], trajectories,
                             [compute_times_s])[0]

    def _results(self, designs: list[Design], chunk: Trajectory, events: list[list[dict]], trajectories: bool,
                 compute_times_s: list | None = None) -> list[DesignResult]:
        """The designs' results from their samples (a Trajectory of (designs, steps) signals): every registered
        metric once over the chunk (compute_chunk_metrics), a Run built only if a metric or the caller asks."""
        data = []
        for i, (design, own) in enumerate(zip(designs, events)):
            trajectory = Trajectory(chunk.time_s, *(value[i] for name, value in vars(chunk).items()
                                                    if name != "time_s"))
            data.append(RunData("", trajectory, design.params, self._road_object(design),
                                {**self._description, "sets": {**self.scenario.sets, **design.settings}}, own,
                                compute_times_s=None if compute_times_s is None else compute_times_s[i]))
        runs = _Built(lambda i: run_of_data(data[i], designs[i], self.scenario), len(data))
        metrics = compute_chunk_metrics(Runs(chunk, data, runs, [None] * len(data)))
        results = []
        for i, (design, values) in enumerate(zip(designs, metrics)):
            values = {**values, **outcome_of(events[i]), "recording": None}
            run = None
            if trajectories:
                run = runs[i]
                run.metrics, run.parameters = values, dict(run.parameters)
            results.append(DesignResult(design.settings, values, run))
        return results


class _Built(Sequence):
    """A sequence whose item i is make(i), made when first asked for."""

    def __init__(self, make: Callable[[int], object], length: int):
        self._make, self._items = make, [None] * length

    def __len__(self) -> int:
        return len(self._items)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        if self._items[i] is None:
            self._items[i] = self._make(i)
        return self._items[i]


# The compiled loop's first use in a process imports numba and loads the loop from numba's cache (most of a second).
# Until the car-steps run without it, a batch's own included, reach what that costs on the plant's own engine,
# designs run there (the same numbers); then it is loaded, once (rent or buy: never much more than twice the
# cheaper choice). A short single run (quartercar.simulate) thus never imports numba.
COMPILED_LOOP_CAR_STEPS = 60_000
_uncompiled_car_steps = 0


def _compiled_loop_pays(car_steps: int) -> bool:
    global _uncompiled_car_steps
    if car_steps == 0 or _KERNEL in sys.modules or _uncompiled_car_steps + car_steps >= COMPILED_LOOP_CAR_STEPS:
        return True
    _uncompiled_car_steps += car_steps
    return False


_KERNEL = "quartercar_scenario.batched_kernel"


def compiled_loop():
    """The compiled loop's module (batched_kernel.py), numba imported with it on first use."""
    return importlib.import_module(_KERNEL)


def _reuse_freed_memory(size: int) -> None:
    """Let blocks up to `size` bytes be reused once freed. glibc serves a block above its mmap threshold (128 KiB at
    first) by a fresh mapping, faulted in page by page on every use, until a freed mapped block raises the threshold
    to its size (mallopt(3)); a chunk's metrics make many such temporaries, and their faults cost the first batch
    of a process most of its metrics' time. An untouched block costs nothing to make and free."""
    np.empty(size, dtype=np.uint8)


@functools.cache
def _names(cls: type) -> frozenset[str]:
    return frozenset(cls.names())


def _varied(base, design: dict):
    """base (a Settings instance whose class has no rule across its fields) with the design's values of its fields:
    each checked by its own spec, as a new instance would (the base's were already)."""
    cls = type(base)
    own = {k: v for k, v in design.items() if k in _names(cls)}
    if not own:
        return base
    varied = copy.copy(base)
    for spec in cls.specs():
        if spec.name in own:
            object.__setattr__(varied, spec.name, spec.check(own[spec.name], cls.error))
    return varied


@functools.lru_cache(maxsize=4096)
def _controller(name: str, values: tuple, time_step: float):
    """The controller as its node would host it (an LQR designs its gain once per model and weights)."""
    return controller_for(name, dict(values), time_step)


@functools.lru_cache(maxsize=4096)
def _rows(params: QuarterCarParameters, time_step: float) -> np.ndarray:
    m = discretize(params, time_step)
    return np.column_stack((m.phi, m.gamma_force, m.gamma_road0, m.gamma_road1))


def _decay(actuator: ActuatorSettings, time_step: float) -> float:
    from quartercar_plant.actuator import Actuator

    return Actuator(actuator, time_step).decay


@functools.lru_cache(maxsize=64)
def _road_object(profile: str, key: tuple):
    return pick_road(profile, dict(key))


@functools.lru_cache(maxsize=64)
def _road_samples(profile: str, key: tuple, dt_ns: int, steps: int) -> np.ndarray:
    """The heights the road node's block sampler sends for steps 0..steps, as the offline loop reads them."""
    height = BlockSampler(functools.partial(road_height, _road_object(profile, key)), dt_ns).height
    samples = np.array([height(k) for k in range(steps + 1)])
    samples.flags.writeable = False
    return samples




def _events(design: Design, ran: int, rejected: int, clamped: int, wall_s: float, body: float, wheel: float,
            steps: int) -> list[dict]:
    """The plant engine's events for a batched design: started, diverged if it stopped early, finished."""
    dt = design.loop.time_step
    events = [{"event": contract.STARTED, "mode": "lockstep", "time_step": dt, "steps": steps,
               "parameters": fields_of(design.params)}]
    if ran < steps:
        limit = design.loop.divergence_limit
        # PlantEngine._diverged's message, word for word.
        message = (f"state diverged at t={ran * dt:.3f} s: body {body:.3g} m, wheel {wheel:.3g} m from the road, "
                   f"beyond divergence_limit={limit} m (unstable gains?)")
        events.append({"event": contract.DIVERGED, "step": ran, "message": message})
    events.append({"event": contract.FINISHED, **_finished(ran, wall_s, rejected, clamped)})
    return events


def _finished(steps: int, wall_s: float, rejected: int, clamped: int) -> dict:
    return {"mode": "lockstep", "steps": steps, "wall_time_s": wall_s,
            "steps_per_s": float(steps / wall_s) if wall_s > 0 else None, "controller_timeouts": 0,
            "controller_switches": 0, "duplicate_answers": 0, "late_answers": 0, "rejected_forces": rejected,
            "clamped_forces": clamped, "fallback_spans": 0, "fallback_time_s": 0.0, "road_stale_spans": 0,
            "road_stale_time_s": 0.0, "degraded": "", "first_clock_repeats": 0}


def run_exact(design: Design, scenario: Scenario, road) -> tuple[Trajectory, list[dict], np.ndarray]:
    """One design on the plant's own engine over the offline loop's direct transport, not recorded: the path of
    a design the compiled loop does not cover (its trajectory holds the true state, as a recording's loader
    reads it), with its controller's compute time per force as its host measured it."""
    rows = []
    dt_ns = round(scenario.time_step * 1e9)
    plant = QuarterCarPlant(design.params, scenario.time_step)
    car = plant.car
    modelled = design.actuator.active or design.sensors.active

    def record(time_ns: int, commands: list[float]) -> None:
        x1, v1, x2, v2 = car.physical_state
        acceleration = car.body_acceleration()
        if not modelled:  # as batched_kernel: the IMU's reading, which carries gravity
            acceleration = (acceleration + layout.STANDARD_GRAVITY) - layout.STANDARD_GRAVITY
        rows.append((time_ns // dt_ns, x1, x2, v1, v2, acceleration, car.applied_force, commands[0], car.road_height))

    controller = controller_for(scenario.controller, design.values, scenario.time_step)
    controller.compute_times_s = []
    started = time.monotonic()
    engine = run_direct(plant, [controller], [road], int(round(scenario.duration / scenario.time_step)), record,
                        scenario.time_step, control_period=float(design.values.get("control_period", 0.0)),
                        actuator=design.actuator, sensors=design.sensors,
                        actuator_force_limit=design.loop.actuator_force_limit, stop_on_divergence=True,
                        loop=design.loop, preview=PreviewSettings.pick(design.values))
    columns = np.array(rows, dtype=float).reshape(len(rows), 9).T
    columns[0] *= dt_ns * 1e-9
    events = [{"event": name, **fields} for name, fields in engine.transport.events]
    for event in events:
        if event["event"] == contract.FINISHED and not event.get("wall_time_s"):
            event["wall_time_s"] = time.monotonic() - started
    return Trajectory(*np.ascontiguousarray(columns)), events, np.array(controller.compute_times_s)


def run_of_data(data: RunData, design: Design, scenario: Scenario) -> Run:
    """The Run a recording of this design would load as (recording_metrics.load_run), from its RunData; its
    parameters a mapping that makes each node's when first read (node_parameters: the controller metric reads one)."""
    t = data.trajectory
    parameters = _NodeParameters(node_parameter_makers(scenario, design.values, data.road, design.controller,
                                                       (design.params, design.loop, design.actuator, design.sensors)))
    return Run({}, t.time_s, t.body_displacement_m, t.wheel_displacement_m, t.road_m, t.force_n, None,
               t.body_acceleration_mps2, t.command_n, data.events, parameters, data)


class _NodeParameters(Mapping):
    """Node parameters by node name, each node's made when first read."""

    def __init__(self, makers: dict[str, Callable[[], dict]]):
        self._makers, self._made = makers, {}

    def __getitem__(self, node: str) -> dict:
        if node not in self._made:
            self._made[node] = self._makers[node]()
        return self._made[node]

    def __iter__(self):
        return iter(self._makers)

    def __len__(self) -> int:
        return len(self._makers)


def sweep_groups(runs: list) -> list[tuple[Scenario, list]]:
    """The study runs (study_file.StudyRun) the batched engine can take, grouped by the scenario they vary: the same
    road, controller, duration, time step and params files, their --set values the designs."""
    from quartercar_scenario.engines import ENGINES, RunOptions

    groups: dict[tuple, tuple[Scenario, list]] = {}
    for run in runs:
        s = run.scenario
        try:
            ENGINES["batched"].check(s, RunOptions())
        except ScenarioError:
            continue
        key = (s.profile, s.controller, s.duration, s.time_step, s.params_files)
        if key not in groups:
            groups[key] = (Scenario(profile=s.profile, controller=s.controller, duration=s.duration,
                                    time_step=s.time_step, params_files=s.params_files), [])
        groups[key][1].append(run)
    return list(groups.values())


def run_sweep_batch(scenario: Scenario, designs: list[tuple[str, dict]]) -> list[dict]:
    """A sweep worker's task: each (label, sets) as the outcome sweep_task.run_task gives for a run. A setting no node
    of the run declares is left out, as those nodes ignore it."""
    import os
    import socket

    declared = set().union(*(scenarios.node_parameters().get(node, ()) for node in scenario.run_nodes()))
    started = time.time()
    results = Batch(scenario, [{k: v for k, v in sets.items() if k in declared} for _, sets in designs]).run()
    ended = time.time()
    return [{"label": label, "host": socket.gethostname(), "worker_pid": os.getpid(), "domain_id": None,
             "status": result.metrics["status"], "message": result.metrics.get("message", ""),
             "metrics": result.metrics, "start_time": started, "end_time": ended}
            for (label, _), result in zip(designs, results)]


def designs_scenario(common: dict) -> Scenario:
    """The scenario every design varies (simulate's keyword arguments: profile, controller, duration, set,
    time_step)."""
    unknown = sorted(set(common) - {"profile", "controller", "duration", "set", "time_step"})
    if unknown:
        raise TypeError(f"simulate_batch got an unexpected keyword argument {unknown[0]!r}")
    return Scenario(profile=common.get("profile", "step"), controller=common.get("controller") or "pid",
                    duration=float(common.get("duration", 10.0)), time_step=float(common.get("time_step", 1e-3)),
                    sets=dict(common.get("set") or {}))


__all__ = ["Batch", "DesignResult", "designs_scenario", "run_exact", "run_of_data"]
