"""The nodes of `ros2 launch quartercar simulate.launch.py`: what `quartercar simulate` starts for one run, as
NodeSpecs (no launch imports: the launch file maps each to a launch_ros Node).

The scenario's own nodes (Scenario.nodes()) and its recorder (Scenario.recorder()), with their names and
parameters, plus robot_state_publisher. Two differences, since a launch has no orchestrator:

- simulate starts its plant with autostart off and sends /plant/start once its recorder sees every topic. Here the
  plant starts itself (autostart) once every reader of /plant/joint_states that the launch starts is matched:
  min_state_subscribers counts them all, the recorder included, so no step goes unrecorded.
- simulate sends the recorder the run's provenance on /recorder/metadata; here it is the recorder's metadata_json,
  from the nodes' parameters as launched, so `quartercar metrics` reads the file as it reads simulate's.

robot_state_publisher reads one joint_states topic, so two run: `robot_state_publisher` on /plant/joint_states (body
and wheels) and `road_state_publisher` on /plant/road (the road under each wheel). Both get the URDF the plant
publishes (plant_robot_description of the plant's parameters: the function the plant uses), and each republishes
it under its own name, so the plant stays the one publisher of /robot_description.
"""
from __future__ import annotations

import json
import os

from quartercar_common import contract
from quartercar_plant.description import plant_robot_description
from quartercar_scenario.provenance import provenance
from quartercar_scenario.scenario import NodeSpec, Scenario, ScenarioError, default_output

# name: (default, description), for the launch file's DeclareLaunchArgument.
ARGUMENTS = {
    "profile": ("step", "road profile (quartercar simulate --profile)"),
    "controller": ("pid", "registered controller (quartercar controllers)"),
    "mode": ("lockstep", "lockstep (the plant is the clock) or realtime"),
    "duration": ("10.0", "s of simulated time"),
    "output": ("", "MCAP file to record (default: runs/<time>-<profile>-<controller>.mcap)"),
    "model": ("quarter", "quarter, half or full car (a controller per corner)"),
}
# robot_state_publisher node name -> the JointState topic it reads.
STATE_PUBLISHERS = {"robot_state_publisher": contract.PLANT_JOINT_STATES, "road_state_publisher": contract.PLANT_ROAD}


def scenario_of(arguments: dict[str, str]) -> Scenario:
    """The scenario of the launch arguments (strings, as launch gives them; missing ones at their defaults)."""
    values = {name: arguments.get(name, default) for name, (default, _) in ARGUMENTS.items()}
    unknown = set(arguments) - set(ARGUMENTS)
    if unknown:
        raise ScenarioError(f"unknown launch argument {sorted(unknown)[0]}; known: {', '.join(ARGUMENTS)}")
    try:
        duration = float(values["duration"])
    except ValueError:
        raise ScenarioError(f"duration must be a number of seconds, got {values['duration']!r}") from None
    sets = {} if values["model"] == "quarter" else {"model": values["model"]}
    return Scenario(profile=values["profile"], controller=values["controller"], mode=values["mode"],
                    duration=duration, sets=sets)


def state_subscribers(scenario: Scenario, specs: list[NodeSpec]) -> int:
    """The launched nodes that read /plant/joint_states: the controllers, the recorder, robot_state_publisher
    and, in realtime (they answer the state, not /clock), the roads."""
    controllers = sum(spec.executable == "controller_node" for spec in specs)
    roads = len(scenario.tracks) if scenario.mode == "realtime" else 0
    return controllers + roads + 2


def launch_nodes(arguments: dict[str, str], domain_id: int | None = None) -> list[NodeSpec]:
    """Recorder, road(s), controller(s), plant and the two state publishers, for these launch arguments."""
    scenario = scenario_of(arguments)
    output = os.path.abspath(arguments.get("output") or default_output(scenario))
    specs = scenario.nodes()
    plant = next(spec for spec in specs if spec.name == "plant")
    plant.parameters.update(autostart=True, min_state_subscribers=state_subscribers(scenario, specs))
    if domain_id is None:
        domain_id = int(os.environ.get("ROS_DOMAIN_ID") or 0)
    metadata = provenance(scenario, {spec.name: dict(spec.parameters) for spec in specs}, domain_id)
    recorder = scenario.recorder(output, json.dumps(metadata))
    urdf = plant_robot_description(plant.parameters)
    publishers = [NodeSpec("robot_state_publisher", "robot_state_publisher", name,
                           {"robot_description": urdf, "use_sim_time": scenario.mode == "lockstep"},
                           remappings={"joint_states": topic, "robot_description": f"/{name}/robot_description"})
                  for name, topic in STATE_PUBLISHERS.items()]
    return [recorder, *specs, *publishers]
