"""Run metrics from a sampled trajectory (no ROS imports).

Step metrics (all on the body displacement x1, relative to the road's step
height h, because PI and PID drive x1 back to 0) use one reference, the plateau:
the samples while the road is up (ramp-step-ramp: until its plateau ends; step:
the whole run), whose last x1 is the final value:
- steady_state_error_m: the final x1 (the setpoint is 0);
- rise_time_s: from the first time x1 reaches 10 % of h to the first time it reaches 90 % of h;
- settling_time_s: the last time |x1 - final| exceeds 2 % of h, measured from the profile's start;
  None if that is in the last SETTLED_FRACTION of the plateau (x1 still moving as the road leaves it);
- overshoot_pct: (peak x1 - h) / h * 100.
Tire force Ft = kt (x3 - x2), the spring part, compression positive (the damper
part ct x3' of an ideal step is an impulse ct h / dt). max_dynamic_tire_force_n
includes the sample at an ideal step's jump, kt h less the wheel's motion
within that one step, so it depends on dt. peak_tire_unloading_n, the largest
drop below the static load, -min Ft, does not: an upward jump loads the tire,
and the unloading peak is the wheel's rebound, a smooth extremum.
Ride figures: RMS and peak body acceleration, its ISO 2631-1 Wk-weighted RMS, VDV and
comfort reaction (comfort.py), RMS suspension travel, RMS dynamic tire force, and the peak and
RMS of the dynamic tire force relative to the static tire load (Mb + Mu) g.
kt, Mb and Mu are those in force at each sample: a run's plant parameters may change during it.
Validity: the linear tire model holds only while the tire stays compressed:
a dynamic tire force below -static load means wheel lift-off; suspension travel
beyond SUSPENSION_TRAVEL_LIMIT_M would hit the bump stops. Either flag means the
run has left the linear model's range.
Undefined metrics are None (JSON null), never NaN.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from quartercar_analysis.comfort import comfort_metrics_rows
from quartercar_plant.model import QuarterCarParameters
from road_profile.roads import plateau, steady_frequency

STEP_METRICS = ("rise_time_s", "settling_time_s", "overshoot_pct", "steady_state_error_m")
# Stated bump-stop limit for the validity flag: +-0.15 m covers Baja-class travel (about 0.25-0.3 m total).
SUSPENSION_TRAVEL_LIMIT_M = 0.15
# A settled response stays in its band for at least this last share of the plateau's samples.
SETTLED_FRACTION = 0.1


def _none_if_nan(value):
    return None if value is None or not math.isfinite(value) else float(value)


def _first_crossings(signal: np.ndarray, level: float) -> tuple[np.ndarray, np.ndarray]:
    """Per row, (whether, index of the first sample where) signal reaches level (>= it; <= a negative one)."""
    reached = signal >= level if level >= 0 else signal <= level
    return reached.any(axis=-1), reached.argmax(axis=-1)


def step_metrics(time_s: np.ndarray, x1: np.ndarray, step_height: float, start_time: float,
                 plateau_end: float = math.inf) -> dict:
    """Rise, settling, overshoot and steady-state error of x1 for a road step of height h.

    Parameters
    ----------
    time_s, x1 : ndarray
        The samples.
    step_height, start_time : float
        The road's plateau height h (m) and when it starts to rise (s).
    plateau_end : float
        When the road leaves its plateau (s); every figure uses the samples up to it, and the
        final value is the last of them. inf: the road stays up.
    """
    return step_metrics_rows(time_s, np.asarray(x1, dtype=float)[None], step_height, start_time, plateau_end)[0]


def step_metrics_rows(time_s: np.ndarray, x1: np.ndarray, step_height: float, start_time: float,
                      plateau_end: float = math.inf) -> list[dict]:
    """step_metrics of each row of x1 (runs, samples), every run on the same step times."""
    h = step_height
    keep = time_s <= plateau_end
    time_s, x1 = time_s[keep], x1[:, keep]
    out = [dict.fromkeys(STEP_METRICS) for _ in range(len(x1))]
    if x1.shape[1] == 0:
        return out
    final = x1[:, -1]
    if h == 0:
        return [{**o, "steady_state_error_m": f} for o, f in zip(out, final.tolist())]
    scaled = x1 / h  # sign-free: a negative step is a positive one in scaled units
    (has10, i10), (has90, i90) = _first_crossings(scaled, 0.1), _first_crossings(scaled, 0.9)
    rise = np.where(has10 & has90 & (i90 >= i10), time_s[i90] - time_s[i10], np.nan)
    outside = np.abs(x1 - final[:, None]) > 0.02 * abs(h)
    last = outside.shape[1] - 1 - outside[:, ::-1].argmax(axis=1)
    settled = np.where(last < (1.0 - SETTLED_FRACTION) * x1.shape[1], np.maximum(0.0, time_s[last] - start_time),
                       np.nan)
    settling = np.where(outside.any(axis=1), settled, 0.0)
    overshoot = (scaled.max(axis=1) - 1.0) * 100.0
    for o, *values in zip(out, final.tolist(), rise.tolist(), settling.tolist(), overshoot.tolist()):
        o.update(zip(("steady_state_error_m", "rise_time_s", "settling_time_s", "overshoot_pct"), values))
        o["rise_time_s"], o["settling_time_s"] = _none_if_nan(o["rise_time_s"]), _none_if_nan(o["settling_time_s"])
    return out


def steady_amplitude_ratio(time_s, x1, x3, frequency, settle_periods: int = 3) -> float | None:
    """Peak-to-peak x1 over peak-to-peak x3 across the whole periods after settle_periods."""
    return steady_amplitude_ratios(time_s, np.asarray(x1)[None], np.asarray(x3)[None], frequency, settle_periods)[0]


def steady_amplitude_ratios(time_s, x1, x3, frequency, settle_periods: int = 3) -> list[float | None]:
    """steady_amplitude_ratio of each row of x1 and x3 (runs, samples), every run on the same step times."""
    period = 1.0 / frequency
    t_end = time_s[-1]
    t_begin = time_s[0] + settle_periods * period
    whole = math.floor((t_end - t_begin) / period)
    if whole < 1:
        return [None] * len(x1)
    mask = (time_s >= t_end - whole * period)
    road_span = np.ptp(x3[:, mask], axis=1)
    ratio = np.ptp(x1[:, mask], axis=1) / np.where(road_span == 0, 1.0, road_span)
    return [None if span == 0 else value for value, span in zip(ratio.tolist(), road_span.tolist())]


def run_metrics(time_s, x1, x2, accel, force, road, params: QuarterCarParameters, road_settings=None,
                tire_stiffness=None, static_tire_load_n=None) -> dict:
    """The response metrics of one quarter car run: step, ride, travel, tire, force and validity.

    road_settings: the run's road (road_profile.roads): step metrics on its plateau(), the steady amplitude
    ratio at its steady_frequency(); None, or a road with neither: neither.
    tire_stiffness (N/m), static_tire_load_n (N): the values in force at each sample, for a run whose plant
    parameters changed during it; by default params' own, for every sample.
    """
    signals = (np.asarray(a, dtype=float)[None] for a in (x1, x2, accel, force, road))
    in_force = (None if a is None else np.asarray(a, dtype=float)[None] for a in (tire_stiffness, static_tire_load_n))
    return run_metrics_rows(np.asarray(time_s, dtype=float), *signals, [params], [road_settings], *in_force)[0]


def run_metrics_rows(time_s, x1, x2, accel, force, road, params: Sequence[QuarterCarParameters],
                     road_settings: Sequence, tire_stiffness=None, static_tire_load_n=None) -> list[dict]:
    """run_metrics of each row of the signals (runs, samples), every run on the same step times: params and
    road_settings each run's; tire_stiffness and static_tire_load_n, if given, (runs, samples) or (runs, 1)."""
    out = [dict.fromkeys(STEP_METRICS) | {"steady_amplitude_ratio": None} for _ in range(len(x1))]
    for (step, frequency), rows in _by_road(road_settings).items():
        if step is not None:
            for i, values in zip(rows, step_metrics_rows(time_s, x1[rows], *step)):
                out[i].update(values)
        elif frequency is not None:
            for i, ratio in zip(rows, steady_amplitude_ratios(time_s, x1[rows], road[rows], frequency)):
                out[i].update(steady_state_error_m=None, steady_amplitude_ratio=ratio)
    empty = x1.shape[1] == 0
    travel = x1 - x2
    kt = np.array([[p.tire_stiffness] for p in params]) if tire_stiffness is None else tire_stiffness
    static = np.array([[p.static_tire_load_n] for p in params]) if static_tire_load_n is None else static_tire_load_n
    tire_force = kt * (road - x2)  # spring part, compression positive
    tire_load = tire_force / static  # relative to the static load in force at each sample
    rms = (lambda a: [None] * len(a) if empty else np.sqrt(np.mean(a ** 2, axis=1)).tolist())
    peak = (lambda a: [None] * len(a) if empty else np.max(np.abs(a), axis=1).tolist())
    least = (lambda a: [None] * len(a) if empty else np.min(a, axis=1).tolist())
    percent = (lambda values: [None if v is None else 100.0 * v for v in values])
    ride = dict(peak_body_displacement_m=peak(x1), rms_body_accel_mps2=rms(accel), peak_body_accel_mps2=peak(accel))
    comfort = comfort_metrics_rows(time_s, accel)
    figures = dict(
        max_suspension_travel_m=peak(travel),
        rms_suspension_travel_m=rms(travel),
        max_dynamic_tire_force_n=peak(tire_force),
        rms_dynamic_tire_force_n=rms(tire_force),
        peak_tire_unloading_n=[None if v is None else max(0.0, -v) for v in least(tire_force)],
        max_dynamic_tire_load_pct=percent(peak(tire_load)),
        rms_dynamic_tire_load_pct=percent(rms(tire_load)),
        rms_force_n=rms(force),
        peak_force_n=peak(force),
        wheel_lift_off=[None if v is None else v < -1.0 for v in least(tire_load)],
    )
    for i, o in enumerate(out):
        o.update({k: v[i] for k, v in ride.items()})
        o.update(comfort[i])
        o.update({k: v[i] for k, v in figures.items()})
        o["travel_beyond_limit"] = None if empty else o["max_suspension_travel_m"] > SUSPENSION_TRAVEL_LIMIT_M
        o["linear_model_valid"] = None if empty else not (o["wheel_lift_off"] or o["travel_beyond_limit"])
        out[i] = {k: _none_if_nan(v) if isinstance(v, float) else v for k, v in o.items()}
    return out


def _by_road(road_settings: Sequence) -> dict[tuple, list[int]]:
    """The runs' indices by their road's (plateau, steady frequency), each road asked once."""
    seen: dict[int, tuple] = {}
    groups: dict[tuple, list[int]] = {}
    for i, road in enumerate(road_settings):
        if id(road) not in seen:
            seen[id(road)] = (None, None) if road is None else (plateau(road), steady_frequency(road))
        groups.setdefault(seen[id(road)], []).append(i)
    return groups


LOOP_HEALTH = ("late_steps", "late_steps_pct", "jitter_p99_us", "latency_p50_us", "latency_p99_us", "drift_s",
               "controller_timeouts", "controller_switches", "fallback_spans", "fallback_time_s", "road_stale_spans",
               "road_stale_time_s", "duplicate_answers", "late_answers", "rejected_forces", "clamped_forces",
               "foreign_messages", "steps_per_s")


def loop_health(finished_event: dict) -> dict:
    """Timing figures the plant reported at the end of the run (realtime ones are None in lockstep). A run whose
    plant counts no foreign messages (offline, composed, a recording from before the count) had none reach it."""
    return {k: finished_event.get(k, 0 if k == "foreign_messages" else None) for k in LOOP_HEALTH}
