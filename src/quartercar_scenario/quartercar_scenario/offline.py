"""A scenario run by the offline loop instead of the nodes: the same cores with the same parameters,
no processes (sweeps, quick comparisons, and the study report's tests). Lockstep node runs match it to 1e-9.

Covers what the offline loop models: the road profiles, every controller preset, the plant's physical,
actuator and sensor parameters and control_period; not --road-from, swaps or killed controllers.
"""
from __future__ import annotations

from quartercar_analysis.offline import Trajectory, run_offline
from quartercar_controller.interface import host
from quartercar_plant.actuator import ActuatorSettings
from quartercar_plant.model import QuarterCarParameters
from quartercar_plant.sensors import SensorSettings
from quartercar_plant.stepping import LoopSettings
from quartercar_scenario.scenario import Scenario, ScenarioError
from road_profile.roads import pick_road


def controller_for(name: str, sets: dict, time_step: float = 1e-3):
    """The registered controller `name` as its node would run it with these --set values."""
    period = float(sets.get("control_period", 0.0)) or time_step  # a slower controller works at its period
    return host(name, sets, period)


def run_scenario_offline(scenario: Scenario) -> Trajectory:
    if scenario.road_from or scenario.swaps or scenario.kill_controller_at is not None:
        raise ScenarioError("the offline loop runs one controller on a generated road (no --road-from, --swap, "
                            "--kill-controller-at)")
    sets = scenario.node_values()
    road = pick_road(scenario.profile, sets)
    return run_offline(QuarterCarParameters.pick(sets), road, controller_for(scenario.controller, sets,
                                                                               scenario.time_step),
                       scenario.duration, scenario.time_step, control_period=float(sets.get("control_period", 0.0)),
                       actuator=ActuatorSettings.pick(sets), sensors=SensorSettings.pick(sets),
                       actuator_force_limit=float(sets.get("actuator_force_limit",
                                                           LoopSettings().actuator_force_limit)))
