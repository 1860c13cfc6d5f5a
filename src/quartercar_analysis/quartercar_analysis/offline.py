"""The lockstep loop without ROS: the reference for the nodes and the tool for sweeps.

It runs exactly the sequence the lockstep nodes run (state x_k -> force F_k
-> road sample for t_k+1 -> step), with the same core code, so a ROS run and
an offline run of the same scenario agree to rounding.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from quartercar_controller.interface import State
from quartercar_controller.schedule import ControlSchedule
from quartercar_plant.actuator import Actuator, ActuatorSettings
from quartercar_plant.model import QuarterCar, QuarterCarParameters
from quartercar_plant.sensors import Sensors, SensorSettings
from quartercar_plant.stepping import ForceGuard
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
    force_n: np.ndarray                 # F applied over the step ending at t_k (after the actuator)
    command_n: np.ndarray               # F_k commanded in answer to x_k
    road_m: np.ndarray                  # x3(t_k)


def command_of(controller, state: State) -> float:
    """The controller's force for a state (the controller interface); x3 only for one that needs_road,
    as the controller node gives it."""
    if not getattr(controller, "needs_road", False):
        state = dataclasses.replace(state, x3=0.0)
    return controller.command(state)


def run_offline(params: QuarterCarParameters, road: RoadSettings, controller, duration: float,
                time_step: float = 1e-3, control_period: float = 0.0, actuator: ActuatorSettings | None = None,
                sensors: SensorSettings | None = None, actuator_force_limit: float = math.inf) -> Trajectory:
    """controller: an object with command(State) -> force (the controller interface). The options mirror the nodes' (all off by default):
    control_period > 0 updates the controller on that grid and holds its force in between (the
    controller node's rule), actuator and sensors are the plant's models, actuator_force_limit its
    force guard. The trajectory holds the true state; the controller sees the sensors' output."""
    dt_ns = round(time_step * 1e9)
    steps = int(round(duration / time_step))
    car = QuarterCar(params, time_step)
    car.reset(road_height(road, 0.0))
    schedule = ControlSchedule(control_period)
    guard = ForceGuard(actuator_force_limit)
    drive = Actuator(actuator, time_step, actuator_force_limit)
    sense = Sensors(sensors)
    held = 0.0
    out = np.zeros((9, steps))
    for k in range(steps):
        x1, v1, x2, v2 = car.physical_state
        accel = car.body_acceleration()
        m1, mv1, m2, mv2, _ = sense.measure(x1, v1, x2, v2, accel) if sense.settings.active else (x1, v1, x2, v2, 0)
        if schedule.due(k * dt_ns):
            held = command_of(controller, State(k * dt_ns * 1e-9, m1, m2, mv1, mv2, car.road_height))
        out[:, k] = (k * dt_ns * 1e-9, x1, x2, v1, v2, accel, car.applied_force, held, car.road_height)
        car.step(drive.step(guard.check(held)), road_height(road, (k + 1) * dt_ns * 1e-9))
    return Trajectory(*out)
