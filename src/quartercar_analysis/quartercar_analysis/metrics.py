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

import numpy as np

from quartercar_analysis.comfort import comfort_metrics
from quartercar_plant.model import QuarterCarParameters
from road_profile.roads import plateau, steady_frequency

STEP_METRICS = ("rise_time_s", "settling_time_s", "overshoot_pct", "steady_state_error_m")
# Stated bump-stop limit for the validity flag: +-0.15 m covers Baja-class travel (about 0.25-0.3 m total).
SUSPENSION_TRAVEL_LIMIT_M = 0.15
# A settled response stays in its band for at least this last share of the plateau's samples.
SETTLED_FRACTION = 0.1


def _none_if_nan(value):
    return None if value is None or not math.isfinite(value) else float(value)


def _first_crossing(time_s, signal, level):
    idx = np.flatnonzero(signal >= level) if level >= 0 else np.flatnonzero(signal <= level)
    return None if idx.size == 0 else idx[0]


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
    h = step_height
    keep = time_s <= plateau_end
    time_s, x1 = time_s[keep], x1[keep]
    out = dict.fromkeys(STEP_METRICS)
    if x1.size == 0:
        return out
    final = float(x1[-1])
    out["steady_state_error_m"] = final
    if h == 0:
        return out
    scaled = x1 / h  # sign-free: a negative step is a positive one in scaled units
    i10, i90 = _first_crossing(time_s, scaled, 0.1), _first_crossing(time_s, scaled, 0.9)
    if i10 is not None and i90 is not None and i90 >= i10:
        out["rise_time_s"] = float(time_s[i90] - time_s[i10])
    outside = np.flatnonzero(np.abs(x1 - final) > 0.02 * abs(h))
    if outside.size == 0:
        out["settling_time_s"] = 0.0
    elif outside[-1] < (1.0 - SETTLED_FRACTION) * x1.size:
        out["settling_time_s"] = max(0.0, float(time_s[outside[-1]] - start_time))
    out["overshoot_pct"] = float((scaled.max() - 1.0) * 100.0)
    return out


def steady_amplitude_ratio(time_s, x1, x3, frequency, settle_periods: int = 3) -> float | None:
    """Peak-to-peak x1 over peak-to-peak x3 across the whole periods after settle_periods."""
    period = 1.0 / frequency
    t_end = time_s[-1]
    t_begin = time_s[0] + settle_periods * period
    whole = math.floor((t_end - t_begin) / period)
    if whole < 1:
        return None
    mask = (time_s >= t_end - whole * period)
    road_span = np.ptp(x3[mask])
    return None if road_span == 0 else float(np.ptp(x1[mask]) / road_span)


def run_metrics(time_s, x1, x2, accel, force, road, params: QuarterCarParameters, road_settings=None,
                tire_stiffness=None, static_tire_load_n=None) -> dict:
    """The response metrics of one quarter car run: step, ride, travel, tire, force and validity.

    road_settings: the run's road (road_profile.roads): step metrics on its plateau(), the steady amplitude
    ratio at its steady_frequency(); None, or a road with neither: neither.
    tire_stiffness (N/m), static_tire_load_n (N): the values in force at each sample, for a run whose plant
    parameters changed during it; by default params' own, for every sample.
    """
    x1, x2, accel, force, road = (np.asarray(a, dtype=float) for a in (x1, x2, accel, force, road))
    out = dict.fromkeys(STEP_METRICS)
    out["steady_amplitude_ratio"] = None
    step = None if road_settings is None else plateau(road_settings)
    frequency = None if road_settings is None else steady_frequency(road_settings)
    if step is not None:
        out.update(step_metrics(time_s, x1, *step))
    elif frequency is not None:
        out["steady_state_error_m"] = None
        out["steady_amplitude_ratio"] = steady_amplitude_ratio(time_s, x1, road, frequency)
    empty = x1.size == 0
    travel = x1 - x2
    kt = params.tire_stiffness if tire_stiffness is None else np.asarray(tire_stiffness, dtype=float)
    static = params.static_tire_load_n if static_tire_load_n is None else np.asarray(static_tire_load_n, dtype=float)
    tire_force = kt * (road - x2)  # spring part, compression positive
    tire_load = tire_force / static  # relative to the static load in force at each sample
    rms = (lambda a: None if empty else float(np.sqrt(np.mean(a ** 2))))
    peak = (lambda a: None if empty else float(np.max(np.abs(a))))
    out.update(
        peak_body_displacement_m=peak(x1),
        rms_body_accel_mps2=rms(accel),
        peak_body_accel_mps2=peak(accel),
        **comfort_metrics(time_s, accel),
        max_suspension_travel_m=peak(travel),
        rms_suspension_travel_m=rms(travel),
        max_dynamic_tire_force_n=peak(tire_force),
        rms_dynamic_tire_force_n=rms(tire_force),
        peak_tire_unloading_n=None if empty else max(0.0, -float(np.min(tire_force))),
        max_dynamic_tire_load_pct=None if empty else 100.0 * peak(tire_load),
        rms_dynamic_tire_load_pct=None if empty else 100.0 * rms(tire_load),
        rms_force_n=rms(force),
        peak_force_n=peak(force),
        wheel_lift_off=None if empty else bool(np.min(tire_load) < -1.0),
        travel_beyond_limit=None if empty else bool(peak(travel) > SUSPENSION_TRAVEL_LIMIT_M),
    )
    out["linear_model_valid"] = None if empty else not (out["wheel_lift_off"] or out["travel_beyond_limit"])
    return {k: _none_if_nan(v) if isinstance(v, float) else v for k, v in out.items()}


LOOP_HEALTH = ("late_steps", "late_steps_pct", "jitter_p99_us", "latency_p50_us", "latency_p99_us", "drift_s",
               "controller_timeouts", "controller_switches", "fallback_spans", "fallback_time_s", "road_stale_spans",
               "road_stale_time_s", "duplicate_answers", "late_answers", "rejected_forces", "clamped_forces",
               "foreign_messages", "steps_per_s")


def loop_health(finished_event: dict) -> dict:
    """Timing figures the plant reported at the end of the run (realtime ones are None in lockstep). A run whose
    plant counts no foreign messages (offline, composed, a recording from before the count) had none reach it."""
    return {k: finished_event.get(k, 0 if k == "foreign_messages" else None) for k in LOOP_HEALTH}
