"""Road transmissibility measured through the nodes, against the linear model's analytic curves.

One lockstep run per controller preset over a multisine road (default: exact per-tone estimate from
the last whole periods, after the slowest closed-loop mode has decayed) or a chirp followed by a
quiet tail as long as that settle time (H1 estimate over the whole record).
The analytic curve of each run is computed from the parameters its nodes reported (the recording's
provenance), for the controllers whose linear model is known: passive and the PID node.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass, field

import numpy as np

from quartercar_analysis.frequency_response import (
    RESPONSE_LABELS,
    RESPONSES,
    LinearController,
    analytic_transmissibility,
    h1_estimate,
    multisine_estimate,
    settle_time,
)
from quartercar_analysis.loop import pid_controller_tf
from quartercar_analysis.recording_metrics import RunData, load_run
from quartercar_controller import interface
from quartercar_controller.passive import PassiveController
from quartercar_controller.pid import PidController, PidSettings
from quartercar_plant.model import QuarterCarParameters
from quartercar_scenario.scenario import Scenario, ScenarioError, controller_names, node_parameters
from road_profile.roads import make_road, parameter_specs

EXCITATIONS = ("multisine", "chirp")
SETTLE_TOLERANCE = 1e-4       # the slowest mode's remaining fraction when the analysed window starts
UNMODELLED_SETTLE_S = 10.0    # settle time for a controller whose linear model is unknown
CHIRP_TAIL_S = 5.0            # run on after the sweep, so its end's response is in the record
COLUMNS = ["controller", "response", "frequency_hz", "measured_magnitude", "measured_phase_deg",
           "analytic_magnitude", "analytic_phase_deg", "magnitude_error_pct", "complex_error_pct"]


class FrequencyError(ValueError):
    """A bad frequency-response option; the message names it."""


@dataclass
class FrequencyOptions:
    controllers: tuple[str, ...] = ()  # (): every registered controller
    excitation: str = "multisine"
    amplitude: float = 0.01           # m, the road's peak
    period: float = 4.0               # s, multisine: frequency resolution 1/period
    periods: int = 1                  # multisine: whole periods analysed
    min_frequency: float = 0.25       # Hz
    max_frequency: float = 25.0       # Hz
    tones: int = 30                   # multisine: log-spaced tones (merged when they round to one harmonic)
    settle: float | None = None       # s before the analysed window; None: from the closed loop's slowest pole
    chirp_duration: float = 40.0      # s
    chirp_method: str = "logarithmic"
    segment: float | None = None      # s, chirp: Welch segments; None: the whole record, one window
    time_step: float = 1e-3
    sets: dict = field(default_factory=dict)

    def __post_init__(self):
        self.controllers = tuple(dict.fromkeys(self.controllers or controller_names()))
        unknown = [c for c in self.controllers if c not in controller_names()]
        if unknown:
            raise FrequencyError(f"--controller must be among {', '.join(controller_names())}, got {unknown[0]!r}")
        if self.excitation not in EXCITATIONS:
            raise FrequencyError(f"--excitation must be one of {', '.join(EXCITATIONS)}, got {self.excitation!r}")
        for name in ("amplitude", "period", "min_frequency", "max_frequency", "chirp_duration", "time_step",
                     *(("segment",) if self.segment is not None else ())):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise FrequencyError(f"--{name.replace('_', '-')} must be > 0, got {value}")
        if self.settle is not None and not (math.isfinite(self.settle) and self.settle >= 0):
            raise FrequencyError(f"--settle must be >= 0 s, got {self.settle}")
        if not (isinstance(self.periods, int) and self.periods >= 1):
            raise FrequencyError(f"--periods must be an integer >= 1, got {self.periods}")
        if self.max_frequency >= 0.5 / self.time_step:
            raise FrequencyError(f"--max-frequency must be below the Nyquist frequency {0.5 / self.time_step:g} Hz")
        road_parameters = {spec.name for spec in parameter_specs(self.excitation)}
        for name in self.sets:
            if name in road_parameters:
                raise FrequencyError(f"--set {name}: the road is set by the frequency options")
        self.road()  # the road node's own checks, before any process starts

    def road(self):
        """The excitation road (road_profile.chirp's Chirp or Multisine)."""
        try:
            return make_road(self.excitation, **{k: v for k, v in self.road_sets().items() if k != "profile"})
        except ValueError as error:
            raise FrequencyError(str(error)) from None

    def road_sets(self) -> dict:
        common = {"profile": self.excitation, "amplitude": float(self.amplitude), "start_time": 0.0}
        if self.excitation == "chirp":
            return {**common, "chirp_start_frequency": float(self.min_frequency),
                    "chirp_end_frequency": float(self.max_frequency), "chirp_duration": float(self.chirp_duration),
                    "chirp_method": self.chirp_method}
        return {**common, "multisine_period": float(self.period), "multisine_min_frequency": float(self.min_frequency),
                "multisine_max_frequency": float(self.max_frequency), "multisine_tones": int(self.tones)}


@dataclass
class ControllerResponse:
    controller: str
    status: str
    recording: str
    frequency_hz: np.ndarray
    measured: dict[str, np.ndarray]
    analytic: dict[str, np.ndarray] | None
    message: str = ""
    coherence: np.ndarray | None = None
    params: QuarterCarParameters | None = None      # the plant as its node reported it
    model: LinearController | None = None           # the controller's linear model, None if unknown

    def errors_pct(self) -> dict[str, dict[str, float]]:
        """Largest magnitude and complex errors against the analytic curve, per response (percent)."""
        if self.analytic is None:
            return {}
        out = {}
        for name in RESPONSES:
            measured, analytic = self.measured[name], self.analytic[name]
            out[name] = {"magnitude": float(np.max(np.abs(np.abs(measured) / np.abs(analytic) - 1.0)) * 100.0),
                         "complex": float(np.max(np.abs(measured - analytic) / np.abs(analytic)) * 100.0)}
        return out


# --- linear models of the controllers --------------------------------------------------------------
def _pid_model(values: dict) -> LinearController:
    pid = PidSettings(**{k: v for k, v in values.items() if k in PidSettings.names()})
    return LinearController(pid_controller_tf(pid.kp, pid.ki, pid.kd, N=pid.derivative_filter), pid.measurement)


def _linear_model(preset: str, values: dict) -> LinearController | None:
    """The linear model of a registered controller with these parameters: passive (no force that depends on
    the state) and the PID; None for the others."""
    cls = interface.controller_class(preset)
    if issubclass(cls, PassiveController):
        return LinearController()
    if issubclass(cls, PidController):
        return _pid_model(values)
    return None


def planned_model(options: FrequencyOptions, preset: str) -> LinearController | None:
    """The linear model of a preset before its run (for the settle time): its defaults plus --set."""
    name = Scenario.node_name(preset)
    defaults = dataclasses.asdict(interface.make_parameters(interface.controller_class(preset), {}))
    routed = {k: v for k, v in options.sets.items() if k in node_parameters()[name]}
    return _linear_model(preset, {**defaults, **routed})


def recorded_model(run: RunData, preset: str) -> LinearController | None:
    """The linear model of the controller as its node reported its parameters in the recording."""
    name = Scenario.node_name(preset)
    values = {k: json.loads(v) for k, v in run.metadata.get(f"quartercar.parameters.{name}", {}).items()}
    if not values:
        return None
    return _linear_model(preset, values)


def plant_of(options: FrequencyOptions) -> QuarterCarParameters:
    try:
        return QuarterCarParameters(**{k: v for k, v in options.sets.items() if k in QuarterCarParameters.names()})
    except ValueError as error:
        raise FrequencyError(str(error)) from None


def settle_for(options: FrequencyOptions, preset: str) -> float:
    """Seconds before the analysed window: given, or until the slowest closed-loop mode is down to 1e-4."""
    if options.settle is not None:
        return float(options.settle)
    model = planned_model(options, preset)
    if model is None:
        return UNMODELLED_SETTLE_S
    return settle_time(plant_of(options), model, SETTLE_TOLERANCE)


# --- runs ------------------------------------------------------------------------------------------
def scenario_for(options: FrequencyOptions, preset: str, settle: float) -> Scenario:
    if options.excitation == "multisine":
        duration = (math.ceil(settle / options.period - 1e-9) + options.periods) * options.period
    else:
        duration = math.ceil((options.chirp_duration + max(CHIRP_TAIL_S, settle)) * 10.0) / 10.0
    try:
        return Scenario(profile=options.excitation, controller=preset, duration=float(duration),
                        time_step=float(options.time_step),
                        sets={**options.sets, **{k: v for k, v in options.road_sets().items() if k != "profile"}},
                        label=f"frequency-{options.excitation}-{preset}")
    except ScenarioError as error:
        raise FrequencyError(str(error)) from None


def estimate(run: RunData, options: FrequencyOptions) -> tuple[np.ndarray, dict, np.ndarray | None]:
    t = run.trajectory
    signals = (t.time_s, t.body_displacement_m, t.wheel_displacement_m, t.wheel_velocity_mps, t.road_m, run.params)
    if options.excitation == "multisine":
        frequency, _, _ = run.road.tones()
        return frequency, multisine_estimate(*signals, frequency, options.period, options.periods), None
    frequency, responses, coherence = h1_estimate(*signals, segment_s=options.segment)
    band = (frequency >= options.min_frequency) & (frequency <= options.max_frequency)
    return (frequency[band], {k: v[band] for k, v in responses.items()},
            None if coherence is None else coherence[band])


def measure(runner, options: FrequencyOptions, runs_dir: str, progress=lambda items: items,
            log=lambda *_: None) -> list[ControllerResponse]:
    results = []
    for preset in progress(list(options.controllers)):
        settle = settle_for(options, preset)
        if not math.isfinite(settle):
            log(f"{preset}: the closed loop is unstable; not measured")
            results.append(ControllerResponse(preset, "unstable", "", np.array([]), {}, None,
                                              "closed loop unstable (a pole in the right half plane)"))
            continue
        scenario = scenario_for(options, preset, settle)
        result = runner.run(scenario, os.path.join(runs_dir, f"{scenario.label}.mcap"))
        run = load_run(result.output)
        if result.status != "finished":
            results.append(ControllerResponse(preset, result.status, result.output, np.array([]), {}, None,
                                              result.message))
            continue
        frequency, measured, coherence = estimate(run, options)
        model = recorded_model(run, preset)
        analytic = None if model is None else analytic_transmissibility(run.params, frequency, model)
        results.append(ControllerResponse(preset, result.status, result.output, frequency, measured, analytic,
                                          coherence=coherence, params=run.params, model=model))
    return results


# --- outputs ---------------------------------------------------------------------------------------
def _phase_deg(value):
    return float(np.degrees(np.angle(value)))


def rows(results: list[ControllerResponse]) -> list[dict]:
    """One row per controller, response and frequency."""
    out = []
    for r in results:
        for name in RESPONSES if r.measured else ():
            for i, f in enumerate(r.frequency_hz):
                measured = r.measured[name][i]
                row = {"controller": r.controller, "response": name, "frequency_hz": float(f),
                       "measured_magnitude": float(abs(measured)), "measured_phase_deg": _phase_deg(measured),
                       "analytic_magnitude": None, "analytic_phase_deg": None, "magnitude_error_pct": None,
                       "complex_error_pct": None}
                if r.analytic is not None:
                    analytic = r.analytic[name][i]
                    row.update(analytic_magnitude=float(abs(analytic)), analytic_phase_deg=_phase_deg(analytic),
                               magnitude_error_pct=float((abs(measured) / abs(analytic) - 1.0) * 100.0),
                               complex_error_pct=float(abs(measured - analytic) / abs(analytic) * 100.0))
                if r.coherence is not None:
                    row["coherence"] = float(r.coherence[i])
                out.append(row)
    return out


def summary_rows(results: list[ControllerResponse]) -> list[dict]:
    out = []
    for r in results:
        row = {"controller": r.controller, "status": r.status, "tones": int(r.frequency_hz.size),
               "recording": r.recording, "message": r.message}
        for name, errors in r.errors_pct().items():
            row[f"{name}_max_error_pct"] = errors["complex"]
        for name in RESPONSES if r.measured else ():
            peak = int(np.argmax(np.abs(r.measured[name])))
            row[f"{name}_peak"] = float(abs(r.measured[name][peak]))
            row[f"{name}_peak_hz"] = float(r.frequency_hz[peak])
        out.append(row)
    return out


def plot(results: list[ControllerResponse], options: FrequencyOptions, path: str) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from quartercar_analysis.report import CONTROLLER_STYLE

    fig, axes = plt.subplots(3, 1, figsize=(8.5, 10), sharex=True)
    dense = np.geomspace(options.min_frequency, options.max_frequency, 400)
    estimator = "per-tone DFT" if options.excitation == "multisine" else "H1"
    for r in results:
        if not r.measured:
            continue
        label, color, _ = CONTROLLER_STYLE.get(r.controller, (r.controller, None, "-"))
        curves = None if r.model is None else analytic_transmissibility(r.params, dense, r.model)
        for ax, name in zip(axes, RESPONSES):
            if curves is not None:
                ax.loglog(dense, np.abs(curves[name]), color=color, lw=1.2, label=f"{label}: linear model")
            ax.loglog(r.frequency_hz, np.abs(r.measured[name]), "o" if options.excitation == "multisine" else ".",
                      color=color, ms=4, mfc="none", label=f"{label}: nodes ({estimator})")
    for ax, name in zip(axes, RESPONSES):
        ax.set_ylabel(RESPONSE_LABELS[name])
        ax.grid(alpha=0.3, which="both")
    axes[-1].set_xlabel("frequency [Hz]")
    axes[0].set_title(f"Road transmissibility, {options.excitation} road, measured through the nodes")
    axes[0].legend(fontsize=7, ncol=2, loc="lower left")
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_outputs(results: list[ControllerResponse], options: FrequencyOptions, directory: str) -> dict[str, str]:
    from quartercar_analysis.report import write_tables

    os.makedirs(directory, exist_ok=True)
    table = rows(results)
    write_tables(table, COLUMNS + (["coherence"] if options.segment is not None else []), directory,
                 "frequency_response")
    summary = summary_rows(results)
    with open(os.path.join(directory, "frequency_summary.json"), "w", encoding="utf-8") as stream:
        json.dump({"options": {k: v for k, v in options.__dict__.items()}, "controllers": summary}, stream, indent=2)
    return {"csv": os.path.join(directory, "frequency_response.csv"),
            "json": os.path.join(directory, "frequency_response.json"),
            "summary": os.path.join(directory, "frequency_summary.json"),
            "plot": plot(results, options, os.path.join(directory, "frequency_response.png"))}
