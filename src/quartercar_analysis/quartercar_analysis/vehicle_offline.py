"""The lockstep loop of a half or full car without ROS: the reference for the vehicle nodes.

The same engine and transport as run_offline (quartercar_analysis.offline): state x_k -> one force per
corner -> each track's road sample for t_k+1 -> step, with the same core code (VehiclePlant, the
controllers, the road profiles), so a ROS run and an offline run agree to rounding.
VehicleTrajectory is also what a vehicle recording loads into.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quartercar_analysis.offline import Trajectory, run_direct
from quartercar_plant.vehicles import BODY_COORDINATES, CORNERS, VehicleParameters, VehiclePlant
from road_profile.preview import PreviewSettings


@dataclass
class VehicleTrajectory:
    """Sampled run, row k = step k at t_k; columns per body coordinate or per corner."""

    model: str
    time_s: np.ndarray                  # (n,)
    body_position: np.ndarray           # (n, n_b): heave m, pitch rad (+ nose down), roll rad (+ left up)
    body_velocity: np.ndarray           # (n, n_b): m/s, rad/s
    body_acceleration: np.ndarray       # (n, n_b): m/s^2 (without gravity), rad/s^2
    corner_displacement_m: np.ndarray   # (n, n_c): the body over each corner
    corner_velocity_mps: np.ndarray
    corner_acceleration_mps2: np.ndarray
    wheel_displacement_m: np.ndarray    # (n, n_c)
    wheel_velocity_mps: np.ndarray
    force_n: np.ndarray                 # (n, n_c): F applied over the step ending at t_k
    road_m: np.ndarray                  # (n, n_c): the road under each corner at t_k

    @property
    def corners(self) -> tuple[str, ...]:
        return CORNERS[self.model]

    @property
    def body_coordinates(self) -> tuple[str, ...]:
        return BODY_COORDINATES[self.model]

    def coordinate(self, name: str) -> int:
        return self.body_coordinates.index(name)

    def corner(self, corner: str) -> Trajectory:
        """One corner seen as a quarter car (body over the corner, its wheel and road)."""
        i = self.corners.index(corner)
        n = self.time_s.size
        return Trajectory(self.time_s, self.corner_displacement_m[:, i], self.wheel_displacement_m[:, i],
                          self.corner_velocity_mps[:, i], self.wheel_velocity_mps[:, i],
                          self.corner_acceleration_mps2[:, i], self.force_n[:, i], np.full(n, np.nan),
                          self.road_m[:, i])


def run_vehicle_offline(model: str, params: VehicleParameters, roads: list, controllers: list,
                        duration: float, time_step: float = 1e-3, vehicle_speed: float = 10.0,
                        preview: PreviewSettings | None = None) -> VehicleTrajectory:
    """roads: one road (road_profile.roads) per track; controllers: one per corner, each with command(State) -> force on
    the corner's own state (the controller interface, as run_offline's); preview: the road nodes' /road/preview (a
    rear corner's controller gets its track's a wheelbase delay late)."""
    dt_ns = round(time_step * 1e9)
    steps = int(round(duration / time_step))
    plant = VehiclePlant(model, params, time_step, vehicle_speed)
    if len(roads) != len(plant.tracks) or len(controllers) != len(plant.corners):
        raise ValueError(f"a {model} car needs {len(plant.tracks)} road(s) and {len(plant.corners)} controllers")
    car = plant.car
    rows = {name: [] for name in ("q", "v", "a", "y", "dy", "ay", "z", "dz", "f", "r")}

    def record(_time_ns: int, _commands: list[float]) -> None:
        acceleration = car.body_acceleration()
        for name, value in (("q", car.body_position), ("v", car.body_velocity), ("a", acceleration),
                            ("y", car.corner_displacement), ("dy", car.corner_velocity),
                            ("ay", car.layout.geometry @ acceleration), ("z", car.wheel_displacement),
                            ("dz", car.wheel_velocity), ("f", car.applied_forces), ("r", car.road_heights)):
            rows[name].append(value)
    run_direct(plant, controllers, roads, steps, record, time_step, preview=preview)
    time_s = np.arange(steps) * dt_ns * 1e-9
    return VehicleTrajectory(model, time_s, *(np.array(rows[name]) for name in rows))
