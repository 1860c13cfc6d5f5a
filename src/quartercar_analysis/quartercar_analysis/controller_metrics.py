"""The controller's own figures of a run: its compute time per force, and the LQR's cost (no ROS imports).

- controller_compute_p50_us, controller_compute_p99_us: percentiles of the wall time the controller took for each
  force it computed, as its host measured it (/actuator/compute_time; offline: the offline engine's host; a half or
  full car: every corner's /actuator/<corner>/compute_time, pooled into one sample); None for a recording without
  them and for the designs of the batched engine's compiled loop (stepped by it, or by the plant's engine in its
  stead).
- control_cost: the mean over the run of the LQR's cost per step (lqr.stage_cost), the weighted sum the LQR, the LQ
  preview and the MPC minimize, with the weights of the run's controller where it has them (the LQR's defaults
  otherwise, so every controller of a study is scored alike), on the true state and the applied force; a half or
  full car's, its first corner's (as its quarter-car figures).
"""
from __future__ import annotations

import functools

import numpy as np

from quartercar_analysis.run import Run, Runs, chunked
from quartercar_common import contract
from quartercar_controller.lqr import LqrSettings, stage_costs
from quartercar_plant.stepping import corner_node_name
from quartercar_recording.reader import RecordingError, read_recording


def compute_times_s(path: str) -> np.ndarray:
    """Every compute time (s) the run's controllers reported, every corner's (a half or full car's) in one array;
    empty without a recording or the topics."""
    if not path:
        return np.zeros(0)
    try:
        topics = read_recording(path, topics=contract.COMPUTE_TIME_TOPICS).topics
    except (OSError, RecordingError):
        return np.zeros(0)
    return np.concatenate([np.zeros(0), *(np.asarray(topics[t]["data"], dtype=float) for t in
                                          contract.COMPUTE_TIME_TOPICS if "data" in topics.get(t, {}))])


def controller_weights(run: Run) -> LqrSettings:
    """The LQR weights of the run's controller (its node's recorded parameters; a half or full car's: its first
    corner's node, the corner the quarter-car figures are of), else the LQR's defaults."""
    name = (run.data.scenario or {}).get("controller", "") if run.data is not None else ""
    vehicle = getattr(run.data, "vehicle", None)
    node = corner_node_name(f"{name}_controller", vehicle.corners[0] if vehicle is not None else "")
    values = run.parameters.get(node, {}) if name else {}
    own = tuple((k, v) for k, v in values.items() if k in _WEIGHT_NAMES)
    try:
        return _weights(own)
    except TypeError:  # a value that does not hash (a list from a params file): refused by the pick
        return LqrSettings.pick(dict(own))


_WEIGHT_NAMES = frozenset(LqrSettings.names())


@functools.lru_cache(maxsize=256)
def _weights(values: tuple) -> LqrSettings:
    # A batch's runs mostly share their weights (the defaults, for any controller but the LQR).
    return LqrSettings.pick(dict(values))


@chunked
def controller(runs: Runs) -> list[dict]:
    """The figures above, of each run of the chunk (the cost of all at once, lqr.stage_costs)."""
    out = []
    for data, recording in zip(runs.data, runs.recordings):
        times = getattr(data, "compute_times_s", None)
        if times is None:
            times = compute_times_s(getattr(data, "path", "") or recording or "")
        p50, p99 = (float(np.percentile(times, q) * 1e6) if times.size else None for q in (50, 99))
        out.append({"controller_compute_p50_us": p50, "controller_compute_p99_us": p99})
    t = runs.trajectory
    if t.time_s.size:
        z = np.stack([t.body_displacement_m - t.wheel_displacement_m, t.body_velocity_mps,
                      t.wheel_displacement_m - t.road_m, t.wheel_velocity_mps], axis=1)
        cost = stage_costs([d.params for d in runs.data], [controller_weights(run) for run in runs.runs], z,
                           t.force_n)
        finite = np.isfinite(cost)
        counts = np.count_nonzero(finite, axis=1)
        means = (np.sum(np.where(finite, cost, 0.0), axis=1) / np.maximum(counts, 1)).tolist()
    else:
        counts, means = np.zeros(len(runs)), [None] * len(runs)
    for o, count, mean in zip(out, counts.tolist(), means):
        o["control_cost"] = mean if count else None
    return out
