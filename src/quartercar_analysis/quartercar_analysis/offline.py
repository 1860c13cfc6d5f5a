"""The lockstep loop without ROS: the reference for the nodes and the tool for sweeps.

It runs exactly the sequence the lockstep nodes run (state x_k -> force F_k
-> road sample for t_k+1 -> step), with the same core code, so a ROS run and
an offline run of the same scenario agree to rounding.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quartercar_plant.model import QuarterCar, QuarterCarParameters
from road_profile.profiles import RoadSettings, road_height


@dataclass
class Trajectory:
    """Sampled run, index k = step k at t_k (the layout metrics read)."""

    time_s: np.ndarray
    body_displacement_m: np.ndarray     # x1
    wheel_displacement_m: np.ndarray    # x2
    body_velocity_mps: np.ndarray       # v1
    wheel_velocity_mps: np.ndarray      # v2
    body_acceleration_mps2: np.ndarray  # x1'' without gravity
    force_n: np.ndarray                 # F applied over the step ending at t_k
    command_n: np.ndarray               # F_k commanded in answer to x_k
    road_m: np.ndarray                  # x3(t_k)


def run_offline(params: QuarterCarParameters, road: RoadSettings, controller, duration: float,
                time_step: float = 1e-3) -> Trajectory:
    """controller: any object with update(body_displacement, wheel_displacement) -> force."""
    dt_ns = round(time_step * 1e9)
    steps = int(round(duration / time_step))
    car = QuarterCar(params, time_step)
    car.reset(road_height(road, 0.0))
    out = np.zeros((9, steps))
    for k in range(steps):
        x1, v1, x2, v2 = car.state
        command = controller.update(x1, x2)
        out[:, k] = (k * dt_ns * 1e-9, x1, x2, v1, v2, car.body_acceleration(), car.applied_force,
                     command, car.road_height)
        car.step(command, road_height(road, (k + 1) * dt_ns * 1e-9))
    return Trajectory(*out)
