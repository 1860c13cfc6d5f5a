"""A scenario run by the offline loop instead of the nodes: the same cores with the same parameters,
no processes (sweeps, quick comparisons, and the study report's tests). Lockstep node runs match it to 1e-9.

Covers what the offline loop models: the road profiles, every controller preset, the plant's physical,
actuator and sensor parameters and control_period; not road_from, swaps or killed controllers (check_offline).
"""
from __future__ import annotations

from quartercar_analysis.offline import Trajectory, run_offline
from quartercar_common import contract
from quartercar_controller import interface
from quartercar_plant.actuator import ActuatorSettings
from quartercar_plant.model import QuarterCarParameters
from quartercar_plant.sensors import SensorSettings
from quartercar_plant.stepping import LoopSettings
from quartercar_scenario.scenario import Scenario, ScenarioError
from road_profile.preview import PreviewSettings
from road_profile.roads import pick_road


def controller_for(name: str, sets: dict, time_step: float = 1e-3):
    """The registered controller `name` as its node would run it with these --set values (an interface.Hosted;
    its `parameters`, the Parameters it was made with)."""
    period = float(sets.get("control_period", 0.0)) or time_step  # a slower controller works at its period
    cls = interface.controller_class(name)
    parameters = interface.make_parameters(cls, sets)
    hosted = interface.Hosted(cls, parameters, period)
    hosted.parameters = parameters
    return hosted


def check_offline(scenario: Scenario) -> None:
    """What the offline loop cannot run, refused naming the setting: a user's controller (it has no ROS), a
    replayed road, swaps, a killed controller, the half and full car, realtime."""
    if scenario.controller_command:
        raise ScenarioError("controller_command: the offline engine has no ROS; run it on engine processes",
                            "controller_command")
    for setting, given in (("road_from", scenario.road_from), ("swaps", scenario.swaps),
                           ("kill_controller_at", scenario.kill_controller_at is not None)):
        if given:
            raise ScenarioError(f"{setting}: the offline engine runs one controller on a generated road", setting)
    if scenario.model != "quarter":
        raise ScenarioError("model: the offline engine runs the quarter car", "sets", "model")
    if scenario.mode != "lockstep":
        raise ScenarioError("mode: the offline engine runs lockstep", "mode")


def outcome_of(events: list[dict]) -> dict:
    """A run's status (finished, or its final event: diverged, road_lost) and that event's message."""
    final = next((e for e in events if e.get("event") in (contract.DIVERGED, contract.ROAD_LOST)), None)
    return {"status": final["event"], "message": final.get("message", "")} if final else {"status": "finished"}


def run_scenario_offline(scenario: Scenario) -> Trajectory:
    check_offline(scenario)
    sets = scenario.node_values()
    road = pick_road(scenario.profile, sets)
    return run_offline(QuarterCarParameters.pick(sets), road, controller_for(scenario.controller, sets,
                                                                               scenario.time_step),
                       scenario.duration, scenario.time_step, control_period=float(sets.get("control_period", 0.0)),
                       actuator=ActuatorSettings.pick(sets), sensors=SensorSettings.pick(sets),
                       actuator_force_limit=float(sets.get("actuator_force_limit",
                                                           LoopSettings().actuator_force_limit)),
                       preview=PreviewSettings.pick(sets))
