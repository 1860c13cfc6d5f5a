"""The nonlinear corner's metrics (quartercar_plant.corner) from a run's samples (no ROS imports).

A recording holds the exact state at every step, the force held over each step and the road under each
corner, so each step can be taken again with the plant's own code: a step whose ends disagree on a guard's
side is integrated again to its events (the plant's, to the same time), the others need nothing.

- airborne_time_s: the time a tire carried no load (tire_lift_off); on the half and full car the time at
  least one did, and <corner>_airborne_time_s each corner's. None with tire_lift_off off on every corner.
- peak_tire_force_n: the largest total tire force (static load included) at the steps' ends, with the road
  slope of the step on either side of each sample (an ideal step's one-step ramp is in it: ct h / dt).
- peak_bump_stop_force_n, bump_stop_contacts: the largest bump-stop force at a sample, and how often the
  stop engaged; peak_rebound_stop_force_n, rebound_stop_contacts the same for the rebound stop. None
  without that stop.
"""
from __future__ import annotations

import numpy as np

from quartercar_plant.corner import GUARDS, PiecewiseLinearCorners, stop_forces, tire_forces

KEYS = ("airborne_time_s", "peak_tire_force_n", "peak_bump_stop_force_n", "bump_stop_contacts",
        "peak_rebound_stop_force_n", "rebound_stop_contacts")
TIRE, BUMP, REBOUND = GUARDS.index("tire"), GUARDS.index("bump_stop"), GUARDS.index("rebound_stop")


def corner_metrics(layout, states: np.ndarray, forces: np.ndarray, roads: np.ndarray, time_step: float) -> dict:
    """The metrics above for a run of `layout` (vehicles.CornerLayout).

    states: (n, 2 n_b + 2 n_c) the physical state [q, q', z, z'] at each step; forces: (n, n_c) the force held
    over the step that ended at each sample; roads: (n, n_c) the road under each corner at each sample."""
    states, forces, roads = (np.asarray(a, dtype=float) for a in (states, forces, roads))
    if len(states) > 1 and layout.static_tire_load is not None and not layout.nonlinear:
        nb, nc = layout.geometry.shape[1], layout.geometry.shape[0]
        peak = linear_peak_tire_forces(layout, states[:, 2 * nb:2 * nb + nc], states[:, 2 * nb + nc:], roads, time_step)
        return {**dict.fromkeys(KEYS), "peak_tire_force_n": float(peak)}
    car = PiecewiseLinearCorners(layout, time_step)
    nc, n = car.corner_count, len(states)
    out = dict.fromkeys(KEYS)
    if n == 0:
        return out
    lift_off = np.asarray(layout.tire_lift_off, dtype=bool)
    slopes = np.diff(roads, axis=0) / time_step if n > 1 else np.zeros((1, nc))
    start = _augmented(states[:-1] if n > 1 else states, forces[1:] if n > 1 else forces,
                       roads[:-1] if n > 1 else roads, slopes)
    end = _augmented(states[1:], forces[1:], roads[1:], slopes) if n > 1 else start
    g_start, g_end = car.guard_values(start), car.guard_values(end)
    peak_tire = float(max(np.max(g_start[:, :nc]), np.max(g_end[:, :nc])))
    out["peak_tire_force_n"] = max(0.0, peak_tire) if lift_off.all() else peak_tire
    airborne, any_airborne, engaged = (_replay(car, start, g_start, g_end, roads, time_step) if n > 1 else
                                       (np.zeros(nc), 0.0, {BUMP: 0, REBOUND: 0}))
    if lift_off.any():
        out["airborne_time_s"] = float(any_airborne)
    if nc > 1:
        out.update({f"{c}_airborne_time_s": float(a) if on else None
                    for c, a, on in zip(layout.corners, airborne, lift_off)})
    nb = layout.geometry.shape[1]
    deflection = states[:, :nb] @ layout.geometry.T - states[:, 2 * nb:2 * nb + nc]
    bump, rebound = stop_forces(layout, deflection)
    initially = g_start[0]
    for kind, name, force in ((BUMP, "bump", bump), (REBOUND, "rebound", rebound)):
        on = car.enabled_guards[kind * nc:(kind + 1) * nc]
        if on.any():
            out[f"peak_{name}_stop_force_n"] = float(np.max(force))
            out[f"{name}_stop_contacts"] = int(engaged[kind] + np.count_nonzero(on & (initially[kind * nc:
                                                                                             (kind + 1) * nc] > 0)))
    return out


def linear_peak_tire_forces(layout, wheel, wheel_rate, roads, time_step: float) -> np.ndarray:
    """peak_tire_force_n of linear layouts (no guard, no event): the tire's total force at both ends of each step
    with that step's road slope, as the general path reads it off the tire's guard. wheel, wheel_rate and roads
    (..., n, n_c), the steps on the second axis from the end; the layout's tire values broadcast against them
    (one layout, or one per leading index as (..., 1, n_c) arrays); the peak over steps and corners."""
    slopes = np.diff(roads, axis=-2) / time_step
    start = tire_forces(layout, roads[..., :-1, :], slopes, wheel[..., :-1, :], wheel_rate[..., :-1, :])
    end = tire_forces(layout, roads[..., 1:, :], slopes, wheel[..., 1:, :], wheel_rate[..., 1:, :])
    return np.maximum(np.max(start, axis=(-2, -1)), np.max(end, axis=(-2, -1)))


def _augmented(states, forces, roads, slopes) -> np.ndarray:
    """The plant's augmented states [x, F, r, s, 1], one per row."""
    return np.hstack([states, forces, roads, slopes, np.ones((len(states), 1))])


def _replay(car: PiecewiseLinearCorners, start, g_start, g_end, roads, time_step):
    """(airborne s per corner, s with any corner airborne, engagements by guard kind) over the run's steps."""
    nc = car.corner_count
    enabled = car.enabled_guards
    base = np.concatenate([np.ones(nc, dtype=bool), np.zeros(3 * nc, dtype=bool)])
    side_start = np.where(enabled, g_start > 0, base)
    side_end = np.where(enabled, g_end > 0, base)
    quiet = ~np.any(side_start != side_end, axis=1)
    off = ~side_start[:, :nc]
    airborne = time_step * np.count_nonzero(off & quiet[:, None], axis=0).astype(float)
    any_airborne = time_step * np.count_nonzero(quiet & off.any(axis=1))
    engaged = {BUMP: 0, REBOUND: 0}
    for k in np.flatnonzero(~quiet):
        car.advance(start[k], tuple(bool(v) for v in side_start[k]), roads[k + 1])
        spans, times = _tire_spans(side_start[k, :nc], car.last_events, nc, time_step)
        airborne += spans
        any_airborne += times
        for _when, index, side in car.last_events:
            kind = index // nc
            if side and kind in engaged:
                engaged[kind] += 1
    return airborne, any_airborne, engaged


def _tire_spans(contact, events, nc: int, time_step: float):
    """Within one step: airborne s per corner and s with any corner airborne, from the tires' events."""
    contact = np.array(contact, dtype=bool)
    airborne = np.zeros(nc)
    any_airborne, last = 0.0, 0.0
    for when, index, side in [*(e for e in events if e[1] < nc), (time_step, -1, None)]:
        span = when - last
        airborne += span * ~contact
        any_airborne += span * (~contact).any()
        if index >= 0:
            contact[index] = side
        last = when
    return airborne, any_airborne
