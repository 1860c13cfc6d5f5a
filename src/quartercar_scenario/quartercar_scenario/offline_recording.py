"""A scenario on the offline engine, recorded: the MCAP file the nodes would have written, with no ROS.

The plant's PlantEngine runs over the offline loop's direct transport (quartercar_analysis.offline), and
each message the nodes publish goes into the recording through the recorder's writer, packed by the same
CDR packers the nodes use (quartercar_common.cdr): /clock, the plant's joint states, IMU and road, the
controller's stamped and plain force, the road's sample and height, the plant's events. Log times are
sim times, as a lockstep recorder's. So `quartercar metrics`, `compare` and `play` read it as any other
run, and its loop messages are a lockstep node run's, byte for byte.
"""
from __future__ import annotations

import dataclasses
import functools
import json
import os

from quartercar_analysis.offline import DirectTransport, run_direct
from quartercar_common import cdr, contract
from quartercar_common.contract import LOOP_DEPTH
from quartercar_plant.actuator import ActuatorSettings
from quartercar_plant.model import STANDARD_GRAVITY, QuarterCarParameters
from quartercar_plant.sensors import SensorSettings
from quartercar_plant.stepping import LoopSettings
from quartercar_plant.vehicles import ModelSettings, QuarterCarPlant
from quartercar_recording.writer import Ros2McapWriter, qos_profiles_yaml
from quartercar_scenario.offline import check_offline, controller_for
from quartercar_scenario.provenance import provenance
from quartercar_scenario.run_protocol import PlantEvents, new_run_id
from quartercar_scenario.run_result import RunResult
from quartercar_scenario.scenario import Scenario
from road_profile.preview import PreviewSettings
from road_profile.roads import pick_road


class RecordingTransport(DirectTransport):
    """The direct transport, writing each step's messages as the recorder would record them."""

    def __init__(self, engine, controllers, roads, control_period, record, *, writer: Ros2McapWriter, run_id: str,
                 controller_node: str, preview=None):
        super().__init__(engine, controllers, roads, control_period, record, preview)
        self.writer, self.run_id = writer, run_id
        qos = qos_profiles_yaml("reliable", "volatile", "keep_last", LOOP_DEPTH)
        latched = qos_profiles_yaml("reliable", "transient_local", "keep_last", 100)
        types = contract.ALL_TOPIC_TYPES
        topics = [contract.CLOCK, contract.PLANT_JOINT_STATES, contract.PLANT_IMU, contract.PLANT_ROAD,
                  contract.ACTUATOR_FORCE_STAMPED, contract.ACTUATOR_FORCE, contract.ROAD_SAMPLE,
                  contract.ROAD_DISPLACEMENT]
        if engine.modelled:
            topics.append(contract.PLANT_TRUE_JOINT_STATES)
        timed = hasattr(controllers[0], "last_compute_time_s")  # a hosted controller (interface.Hosted)
        if timed:
            topics.append(contract.ACTUATOR_COMPUTE_TIME)
        self.channels = {t: self.writer.add_topic(t, types[t], qos) for t in topics}
        self.channels[contract.PLANT_EVENTS] = self.writer.add_topic(contract.PLANT_EVENTS,
                                                                     types[contract.PLANT_EVENTS], latched)
        joints, roads_names = engine.car.joint_names(), engine.car.road_names()
        n = len(joints)
        self.state_packer = cdr.JointStatePacker(joints, n, n, n)
        self.road_packer = cdr.JointStatePacker(roads_names, len(roads_names), len(roads_names))
        self.imu_packer = cdr.ImuPacker(contract.BODY_JOINT, orientation_covariance=cdr.NO_ORIENTATION_COVARIANCE)
        self.force_packer = cdr.JointStatePacker([controller_node], 0, 0, 1)
        self.sample_packer = cdr.JointStatePacker([contract.ROAD_JOINT], 1)
        self.time_ns = 0  # the sim time the recorder's clock shows

    def _write(self, topic: str, data: bytes) -> None:
        self.writer.write(self.channels[topic], self.time_ns, self.time_ns, data)

    def publish_step(self, time_ns, messages) -> None:
        super().publish_step(time_ns, messages)
        self.time_ns = time_ns
        write = self._write
        write(contract.CLOCK, cdr.pack_clock(time_ns))
        if contract.PLANT_TRUE_JOINT_STATES in self.channels:
            write(contract.PLANT_TRUE_JOINT_STATES, self.state_packer.pack(
                time_ns, messages.true_position, messages.true_velocity, messages.true_effort))
        write(contract.PLANT_JOINT_STATES, self.state_packer.pack(time_ns, messages.position, messages.velocity,
                                                                  messages.effort()))
        heave_acceleration, roll_rate, pitch_rate = messages.imu()
        write(contract.PLANT_IMU, self.imu_packer.pack(time_ns, (roll_rate, pitch_rate, 0.0),
                                                       (0.0, 0.0, heave_acceleration + STANDARD_GRAVITY)))
        write(contract.PLANT_ROAD, self.road_packer.pack(time_ns, messages.road, messages.road_velocity()))
        force = self.commands[0]
        write(contract.ACTUATOR_FORCE_STAMPED, self.force_packer.pack(time_ns, (), (), (force,)))
        write(contract.ACTUATOR_FORCE, cdr.pack_float64(force))
        if self.computed[0] and contract.ACTUATOR_COMPUTE_TIME in self.channels:
            write(contract.ACTUATOR_COMPUTE_TIME, cdr.pack_float64(self.controllers[0].last_compute_time_s))

    def publish_clock(self, time_ns) -> None:
        first = not self._clocked
        super().publish_clock(time_ns)
        height = self._roads[0][0]  # the road's block sampler: the heights just answered, from its cache
        step = time_ns // self._dt_ns
        for k in ([step] if first else []) + [step + 1]:
            self._write(contract.ROAD_SAMPLE, self.sample_packer.pack(k * self._dt_ns, (height(k),)))
            self._write(contract.ROAD_DISPLACEMENT, cdr.pack_float64(height(k)))

    def event(self, name, **fields) -> None:
        super().event(name, **fields)
        text = json.dumps({"event": name, "run_id": self.run_id, **fields})
        self._write(contract.PLANT_EVENTS, cdr.encode_string(text))


def node_parameters(scenario: Scenario, sets: dict, road, controller, plant_settings: tuple) -> dict:
    """Each node's parameters at its start, by node name, as the nodes of a node run would declare them: the road's,
    the controller's (offline.controller_for's) and the plant's (plant_settings: its settings objects)."""
    return {name: make() for name, make in node_parameter_makers(scenario, sets, road, controller,
                                                                  plant_settings).items()}


def node_parameter_makers(scenario: Scenario, sets: dict, road, controller, plant_settings: tuple) -> dict:
    """node_parameters' nodes, each one's dict made when its function is called (a batch asks for few of them)."""
    return {
        "road": lambda: {"profile": scenario.profile, **fields_of(road.parameters),
                         **fields_of(PreviewSettings.pick(sets)), "mode": "lockstep", "time_step": scenario.time_step,
                         "track": ""},
        Scenario.node_name(scenario.controller): lambda: {
            **fields_of(controller.parameters), "controller": scenario.controller,
            "corner": "", "control_period": float(sets.get("control_period", 0.0)), "time_step": scenario.time_step},
        "plant": lambda: {k: v for settings in (*plant_settings, _MODEL) for k, v in fields_of(settings).items()},
    }


_MODEL = ModelSettings()


def fields_of(settings) -> dict:
    """A dataclass of settings as a dict, shallow: its fields hold plain values (dataclasses.asdict deep-copies each,
    and a batch asks thousands of times)."""
    return {name: getattr(settings, name) for name in _field_names(type(settings))}


@functools.cache
def _field_names(cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(cls))


def record_scenario_offline(scenario: Scenario, output: str, extra_metadata: dict | None = None) -> RunResult:
    """Run `scenario` on the offline engine (a quarter car, one controller, a generated road) into `output`."""
    check_offline(scenario)
    sets = scenario.node_values()
    params = QuarterCarParameters.pick(sets)
    road = pick_road(scenario.profile, sets)
    actuator, sensors = ActuatorSettings.pick(sets), SensorSettings.pick(sets)
    loop = LoopSettings.pick({**sets, "time_step": scenario.time_step, "duration": scenario.duration})
    controller = controller_for(scenario.controller, sets, scenario.time_step)
    output = os.path.abspath(output)
    os.makedirs(os.path.dirname(output), exist_ok=True)
    if os.path.exists(output):
        os.remove(output)  # as run_protocol.prepare, with no log directory: no node writes one
    node = Scenario.node_name(scenario.controller)
    parameters = node_parameters(scenario, sets, road, controller, (params, loop, actuator, sensors))
    events = PlantEvents(new_run_id())
    result = RunResult(scenario, output, domain_id=-1)
    with Ros2McapWriter(output) as writer:
        writer.add_metadata("quartercar.engine", {"engine": "offline"})
        for name, record in provenance(scenario, parameters, -1, extra_metadata).items():
            writer.add_metadata(name, record)
        transport = functools.partial(RecordingTransport, writer=writer, run_id=events.run_id, controller_node=node)
        engine = run_direct(QuarterCarPlant(params, scenario.time_step), [controller], [road],
                            loop.step_count(), lambda _time_ns, _commands: None, scenario.time_step,
                            control_period=float(sets.get("control_period", 0.0)), actuator=actuator,
                            sensors=sensors, actuator_force_limit=loop.actuator_force_limit,
                            transport_class=transport, stop_on_divergence=True, loop=loop,
                            preview=PreviewSettings.pick(sets))
        for name, fields in engine.transport.events:
            events.add(name, **fields)
        events.finish(result)
        result.recorder_counts = dict(writer.message_counts)
    return result
