"""Metrics of a half or full car run (no ROS imports).

Body motion at the centre of gravity: heave (step metrics on heave for step-like roads, as the
quarter car's on x1), pitch and roll angles, rates and accelerations. Per corner: the quarter car's
travel, tire-load and force figures with the corner's own static tire load, then the worst corner
(or all corners together for RMS force) under the quarter car's names, so the validity flags read
the same. Undefined metrics are None.
"""
from __future__ import annotations

import numpy as np

from quartercar_analysis.metrics import STEP_METRICS, run_metrics, step_metrics
from quartercar_analysis.vehicle_offline import VehicleTrajectory
from quartercar_plant.vehicles import VehicleParameters
from road_profile.roads import plateau

# Per-corner figures kept in the flat metrics dict as <corner>_<name>.
CORNER_METRICS = ("max_suspension_travel_m", "max_dynamic_tire_force_n", "rms_dynamic_tire_load_pct",
                  "rms_force_n", "peak_force_n", "wheel_lift_off")
ANGLES = {"body_pitch": "pitch", "body_roll": "roll"}


def _rms(a):
    return None if a.size == 0 else float(np.sqrt(np.mean(a ** 2)))


def _peak(a):
    return None if a.size == 0 else float(np.max(np.abs(a)))


def body_metrics(traj: VehicleTrajectory) -> dict:
    """Heave (m), pitch and roll (rad): peak displacement, RMS and peak rate and acceleration."""
    heave = traj.coordinate("body_heave")
    out = {"peak_heave_m": _peak(traj.body_position[:, heave]),
           "rms_heave_accel_mps2": _rms(traj.body_acceleration[:, heave]),
           "peak_heave_accel_mps2": _peak(traj.body_acceleration[:, heave])}
    for coordinate, name in ANGLES.items():
        if coordinate not in traj.body_coordinates:
            continue
        i = traj.coordinate(coordinate)
        out.update({f"peak_{name}_rad": _peak(traj.body_position[:, i]),
                    f"rms_{name}_rate_rad_s": _rms(traj.body_velocity[:, i]),
                    f"peak_{name}_rate_rad_s": _peak(traj.body_velocity[:, i]),
                    f"rms_{name}_accel_rad_s2": _rms(traj.body_acceleration[:, i]),
                    f"peak_{name}_accel_rad_s2": _peak(traj.body_acceleration[:, i])})
    return out


def vehicle_metrics(traj: VehicleTrajectory, params: VehicleParameters, road_settings=None) -> dict:
    """The run's metrics (steps/sim_time/wall_time are added by the caller)."""
    out = dict.fromkeys(STEP_METRICS)
    heave = traj.body_position[:, traj.coordinate("body_heave")]
    step = None if road_settings is None else plateau(road_settings)
    if step is not None:
        out.update(step_metrics(traj.time_s, heave, *step))
    out.update(body_metrics(traj))
    corners = {}
    for corner in traj.corners:
        view = traj.corner(corner)
        corners[corner] = run_metrics(view.time_s, view.body_displacement_m, view.wheel_displacement_m,
                                      view.body_acceleration_mps2, view.force_n, view.road_m,
                                      params.quarter_car(corner.split("_")[0]))
    empty = traj.time_s.size == 0

    def worst(key):
        values = [m[key] for m in corners.values() if m[key] is not None]
        return max(values) if values else None

    out.update(max_suspension_travel_m=worst("max_suspension_travel_m"),
               max_dynamic_tire_force_n=worst("max_dynamic_tire_force_n"),
               peak_tire_unloading_n=worst("peak_tire_unloading_n"),
               rms_dynamic_tire_load_pct=worst("rms_dynamic_tire_load_pct"),
               rms_force_n=_rms(traj.force_n),
               peak_force_n=_peak(traj.force_n),
               wheel_lift_off=None if empty else any(m["wheel_lift_off"] for m in corners.values()),
               travel_beyond_limit=None if empty else any(m["travel_beyond_limit"] for m in corners.values()))
    out["linear_model_valid"] = None if empty else not (out["wheel_lift_off"] or out["travel_beyond_limit"])
    for corner, metrics in corners.items():
        out.update({f"{corner}_{key}": metrics[key] for key in CORNER_METRICS})
    return out
