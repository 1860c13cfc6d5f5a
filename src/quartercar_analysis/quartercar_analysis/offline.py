"""The lockstep loop without ROS: the reference for the nodes and the tool for sweeps.

run_offline steps the plant's own PlantEngine (quartercar_plant.engine), the sequence the lockstep
plant node runs (state x_k -> force F_k -> road sample for t_k+1 -> step), over DirectTransport:
the controllers answer by direct call and the road heights are computed in-process, into the same
buffers the node's subscriptions fill. So a ROS run and an offline run of the same scenario agree
to rounding.
"""
from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from quartercar_controller.interface import State
from quartercar_controller.schedule import ControlSchedule
from quartercar_plant.actuator import ActuatorSettings
from quartercar_plant.engine import PlantEngine, StepMessages
from quartercar_plant.model import QuarterCarParameters
from quartercar_plant.sensors import SensorSettings
from quartercar_plant.stepping import LoopSettings
from quartercar_plant.vehicles import QuarterCarPlant
from road_profile.preview import PreviewSettings, RoadPreview
from road_profile.roads import road_height
from road_profile.sampling import BlockSampler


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


def corner_track(car, corner: str) -> tuple[int, int]:
    """(the corner's track index, its wheelbase delay in whole steps): the plant's WheelbaseDelay's view."""
    side = corner.split("_")[1] if "_" in corner else ""
    delay = getattr(car, "delay", None)
    rear = corner.startswith("rear") and delay is not None
    return car.tracks.index(side if side in car.tracks else car.tracks[0]), int(round(delay.delay_steps)) if rear else 0


class DirectTransport:
    """PlantEngine's transport without ROS (lockstep only): every answer is there when the engine waits.

    Each corner's controller answers each state as a controller node does: with command(State) on its
    corner's state (x3 only for a controller that needs_road, the road ahead only for one with a preview_time)
    when its ControlSchedule is due, else with the force it holds. The road ahead is its track's
    road_profile.preview.RoadPreview, the heights the road node sends on /road/preview (a rear corner's: the
    front's a wheelbase delay before). Each track's road answers each clock t as the road node does: with its
    height at t + dt (and at t, the first time), from the node's block sampler. record(time_ns, commands) sees
    each state, before it is integrated, with the corners' commands.
    """

    logger = None  # the force guard counts, silently

    def __init__(self, engine: PlantEngine, controllers: list, roads: list, control_period: float,
                 record: Callable[[int, list[float]], None], preview: PreviewSettings | None = None):
        car = engine.car
        joints, road_joints = car.joint_names(), car.road_names()
        self._corners = []
        for corner, controller, channel in zip(car.corners, controllers, engine.channels):
            suffix = f"_{corner}" if corner else ""
            under = road_joints.index("road" + suffix) if getattr(controller, "needs_road", False) else None
            ahead = self._preview_of(controller, roads, corner, engine, preview)
            self._corners.append((controller.command, ControlSchedule(control_period).due, channel.forces.put,
                                  joints.index("body" + suffix), joints.index("wheel" + suffix), under, ahead))
        # The road node's own sampler: heights computed in blocks of steps, the same numbers the node sends.
        self._roads = [(BlockSampler(functools.partial(road_height, road), engine.dt_ns).height, buffer.put)
                       for road, buffer in zip(roads, engine.roads)]
        self._dt_ns = engine.dt_ns
        self._record = record
        self._clocked = False
        self.commands = [0.0] * len(self._corners)
        self.computed = [False] * len(self._corners)  # whether each corner's command was computed for this state
        self.controllers = controllers
        self.events: list[tuple[str, dict]] = []

    @staticmethod
    def _preview_of(controller, roads: list, corner: str, engine: PlantEngine, preview: PreviewSettings | None):
        """(step -> state.preview) for a controller with a preview_time, else None: its track's preview, a rear
        corner's as the front wheel saw it a wheelbase delay before (rounded to a step)."""
        if not getattr(controller, "preview_time", 0.0) or preview is None or not preview.preview_time:
            return None
        track, delay = corner_track(engine.car, corner)
        sensor = RoadPreview(functools.partial(road_height, roads[track]), engine.dt_ns, preview)
        dt = engine.dt_ns * 1e-9
        resample = getattr(controller, "preview_of", None)
        return lambda step: resample(sensor.heights(step - delay), dt) if resample else sensor.heights(step - delay)

    def stop_requested(self) -> bool:
        return False

    def publish_step(self, time_ns: int, messages: StepMessages) -> None:
        position, velocity, road, commands = messages.position, messages.velocity, messages.road, self.commands
        computed = self.computed
        for i, (command, due, put, body, wheel, under, ahead) in enumerate(self._corners):
            computed[i] = due(time_ns)
            if computed[i]:
                commands[i] = float(command(State(time_ns * 1e-9, position[body], position[wheel], velocity[body],
                                                  velocity[wheel], 0.0 if under is None else road[under],
                                                  () if ahead is None else ahead(time_ns // self._dt_ns))))
            put(time_ns, commands[i])
        self._record(time_ns, commands)

    def publish_clock(self, time_ns: int) -> None:
        step = time_ns // self._dt_ns
        for height, put in self._roads:
            if not self._clocked:
                put(time_ns, height(step))
            put(time_ns + self._dt_ns, height(step + 1))
        self._clocked = True

    def wait(self, answered, timeout: float) -> bool:
        return answered()

    def between_steps(self) -> None:
        pass

    def silence_reason(self) -> str:
        return ""

    def event(self, name: str, **fields) -> None:
        self.events.append((name, fields))


def run_direct(car, controllers: list, roads: list, steps: int, record, time_step: float,
               control_period: float = 0.0, actuator: ActuatorSettings | None = None,
               sensors: SensorSettings | None = None, actuator_force_limit: float = math.inf,
               transport_class=DirectTransport, stop_on_divergence: bool = False,
               loop: LoopSettings | None = None, preview: PreviewSettings | None = None) -> PlantEngine:
    """Run `steps` lockstep steps of `car` (QuarterCarPlant or VehiclePlant) on a PlantEngine over
    DirectTransport (or a subclass, or a factory with its arguments); the state diverging stops the run
    only if stop_on_divergence, as it does the plant node's. Returns the engine (its statistics, its guards,
    its exit code).

    Parameters
    ----------
    controllers : list
        One per corner, each with command(State) -> force (the controller interface).
    roads : list
        One road per track (road_profile.roads: an object with height(t)).
    record : callable
        record(time_ns, commands) for each state before it is integrated (see DirectTransport).
    loop : LoopSettings, optional
        The plant's loop parameters (divergence_limit, ...) as a node would get them; its time_step must be
        `time_step`. Default: LoopSettings(time_step=time_step).
    preview : PreviewSettings, optional
        The road node's preview (/road/preview), for the controllers with a preview_time. Default: none.
    """
    if loop is None:
        loop = LoopSettings(time_step=time_step)
    elif loop.time_step != time_step:
        raise ValueError(f"loop.time_step {loop.time_step:g} s differs from time_step {time_step:g} s")
    engine = PlantEngine(car, loop, None, actuator, sensors,
                         force_limit=actuator_force_limit, stop_on_divergence=stop_on_divergence)
    engine.transport = transport_class(engine, controllers, roads, control_period, record, preview=preview)
    engine.run(steps)
    return engine


def run_offline(params: QuarterCarParameters, road, controller, duration: float,
                time_step: float = 1e-3, control_period: float = 0.0, actuator: ActuatorSettings | None = None,
                sensors: SensorSettings | None = None, actuator_force_limit: float = math.inf,
                preview: PreviewSettings | None = None) -> Trajectory:
    """road: a road (road_profile.roads, e.g. make_road("step")); controller: an object with command(State) ->
    force (the controller interface).
    The options mirror the nodes' (all off by default):
    control_period > 0 updates the controller on that grid and holds its force in between (the
    controller node's rule), actuator and sensors are the plant's models, actuator_force_limit its
    force guard, preview the road node's /road/preview. The trajectory holds the true state; the controller
    sees the sensors' output."""
    steps = int(round(duration / time_step))
    plant = QuarterCarPlant(params, time_step)
    car = plant.car
    rows = []

    def record(time_ns: int, commands: list[float]) -> None:
        x1, v1, x2, v2 = car.physical_state
        rows.append((time_ns * 1e-9, x1, x2, v1, v2, car.body_acceleration(), car.applied_force, commands[0],
                     car.road_height))
    run_direct(plant, [controller], [road], steps, record, time_step, control_period, actuator, sensors,
               actuator_force_limit, preview=preview)
    return Trajectory(*np.ascontiguousarray(np.array(rows, dtype=float).reshape(steps, 9).T))
