"""Start-up checks of a PID against its plant: does the derivative filter or the output limit dominate? (no ROS)

Both run the PID offline, with no output limit, on a road step of the run's height (the hardest input of that
size) and read the force it commands:

- the filter dominates when the peak force differs from that of the same PID with its derivative unfiltered
  (``UNFILTERED`` rad/s: the backward difference at any time step used here) by more than FILTER_SHARE of it;
- the output limit dominates when that unfiltered peak demand exceeds ``output_limit``.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from quartercar_analysis.offline import run_offline
from quartercar_controller.pid import PidController, PidSettings
from quartercar_plant.model import QuarterCarParameters
from road_profile.roads import make_road

UNFILTERED = 1.0e9      # rad/s: N dt >= 1e4 at dt >= 0.01 ms, the backward difference to 1e-4
FILTER_SHARE = 0.2      # a filter that moves the peak force by more than this share of it dominates
CHECK_DURATION_S = 2.0  # long enough for the derivative's and the wheel's peaks
STEP_TIME_S = 0.1       # the road steps after the run has started at rest


def peak_force_demand(plant: QuarterCarParameters, pid: PidSettings, time_step: float, step_height: float) -> float:
    """Peak |F| in N the PID commands, with no output limit, on a road step of step_height m."""
    unlimited = dataclasses.replace(pid, output_limit=np.finfo(float).max)
    road = make_road("step", amplitude=step_height, start_time=STEP_TIME_S)
    run = run_offline(plant, road, PidController(unlimited, time_step), CHECK_DURATION_S, time_step)
    return float(np.max(np.abs(run.command_n)))


def pid_warnings(plant: QuarterCarParameters, pid: PidSettings, time_step: float, step_height: float) -> list[str]:
    """One line per dominating part (none: an empty list); each says what to change.

    Parameters
    ----------
    plant, pid
        The run's plant and PID settings.
    time_step : float
        The PID's period in s.
    step_height : float
        Height of the road step to check with, m (the run's road amplitude).
    """
    if step_height == 0:
        return []
    demand = peak_force_demand(plant, dataclasses.replace(pid, derivative_filter=UNFILTERED), time_step, step_height)
    out = []
    if pid.kd > 0 and pid.derivative_filter < UNFILTERED:
        filtered = peak_force_demand(plant, pid, time_step, step_height)
        if abs(filtered - demand) > FILTER_SHARE * demand:
            out.append(f"derivative_filter {pid.derivative_filter:g} rad/s dominates the PID: on a {step_height:g} m "
                       f"road step it commands a peak of {filtered:.4g} N against {demand:.4g} N unfiltered; raise "
                       f"derivative_filter (1e6 rad/s is the backward difference at this time step)")
    if demand > pid.output_limit:
        out.append(f"output_limit {pid.output_limit:g} N dominates the PID: on a {step_height:g} m road step it "
                   f"demands a peak of {demand:.4g} N; the output saturates")
    return out
