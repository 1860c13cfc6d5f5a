"""The controller's own figures of a run: its compute time per force, and the LQR's cost (no ROS imports).

- controller_compute_p50_us, controller_compute_p99_us: percentiles of the wall time the controller took for each
  force it computed, as its host measured it (/actuator/compute_time; offline: the offline engine's host; a half or
  full car: every corner's /actuator/<corner>/compute_time, pooled into one sample); None
  for a recording without them and for the designs the batched engine steps in its compiled loop.
- control_cost: the mean over the run of the LQR's cost per step (lqr.stage_cost), the weighted sum the LQR, the LQ
  preview and the MPC minimize, with the weights of the run's controller where it has them (the LQR's defaults
  otherwise, so every controller of a study is scored alike), on the true state and the applied force.
"""
from __future__ import annotations

import numpy as np

from quartercar_analysis.run import Run
from quartercar_common import contract
from quartercar_controller.lqr import LqrSettings, stage_cost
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
    """The LQR weights of the run's controller (its node's recorded parameters), else the LQR's defaults."""
    name = (run.data.scenario or {}).get("controller", "") if run.data is not None else ""
    values = run.parameters.get(f"{name}_controller", {}) if name else {}
    return LqrSettings.pick(values)


def controller(run: Run) -> dict:
    data = run.data
    times = getattr(data, "compute_times_s", None)
    if times is None:
        times = compute_times_s(getattr(data, "path", "") or run.recording or "")
    percentile = (lambda q: float(np.percentile(times, q) * 1e6) if times.size else None)
    t = data.trajectory
    z = np.column_stack([t.body_displacement_m - t.wheel_displacement_m, t.body_velocity_mps,
                         t.wheel_displacement_m - t.road_m, t.wheel_velocity_mps])
    cost = stage_cost(data.params, controller_weights(run), z, t.force_n) if t.time_s.size else np.zeros(0)
    finite = cost[np.isfinite(cost)]
    return {"controller_compute_p50_us": percentile(50), "controller_compute_p99_us": percentile(99),
            "control_cost": float(finite.mean()) if finite.size else None}
