"""A scenario run by the offline loop instead of the nodes: the same cores with the same parameters,
no processes (sweeps, quick comparisons, and the study report's tests). Lockstep node runs match it to 1e-9.

Covers what the offline loop models: the road profiles, every controller preset, the plant's physical,
actuator and sensor parameters and control_period; not --road-from, swaps or killed controllers.
"""
from __future__ import annotations

from quartercar_analysis.offline import Trajectory, run_offline
from quartercar_controller.lqr import LqrController, LqrSettings
from quartercar_controller.passive import PassiveController
from quartercar_controller.pid import PidController, PidSettings
from quartercar_controller.skyhook import (
    GroundhookController,
    GroundhookSettings,
    HybridController,
    HybridSettings,
    SkyhookController,
    SkyhookSettings,
)
from quartercar_plant.actuator import ActuatorSettings
from quartercar_plant.model import QuarterCarParameters
from quartercar_plant.sensors import SensorSettings
from quartercar_plant.stepping import LoopSettings
from quartercar_scenario.scenario import HOOK_PRESETS, PID_PRESETS, Scenario, ScenarioError, preset_gains
from road_profile.profiles import RoadSettings

HOOKS = {"skyhook": (SkyhookSettings, SkyhookController), "groundhook": (GroundhookSettings, GroundhookController),
         "hybrid": (HybridSettings, HybridController)}


def _pick(cls, values: dict):
    return cls(**{k: v for k, v in values.items() if k in cls.names()})


def controller_for(preset: str, sets: dict, time_step: float = 1e-3):
    """The controller core a preset's node would run with these --set values."""
    period = float(sets.get("control_period", 0.0)) or time_step  # a slower controller works at its period
    if preset == "passive":
        return PassiveController(sets.get("constant_force", 0.0))
    if preset in PID_PRESETS:
        return PidController(_pick(PidSettings, {**preset_gains(preset), **sets}), period)
    if preset in HOOK_PRESETS:
        settings_class, controller_class = HOOKS[preset]
        return controller_class(_pick(settings_class, sets))
    if preset == "lqr":
        return LqrController(_pick(QuarterCarParameters, sets), period, _pick(LqrSettings, sets))
    raise ScenarioError(f"no offline controller for {preset!r}")


def run_scenario_offline(scenario: Scenario) -> Trajectory:
    if scenario.road_from or scenario.swaps or scenario.kill_controller_at is not None:
        raise ScenarioError("the offline loop runs one controller on a generated road (no --road-from, --swap, "
                            "--kill-controller-at)")
    sets = scenario.sets
    road = _pick(RoadSettings, {**sets, "profile": scenario.profile})
    return run_offline(_pick(QuarterCarParameters, sets), road, controller_for(scenario.controller, sets,
                                                                               scenario.time_step),
                       scenario.duration, scenario.time_step, control_period=float(sets.get("control_period", 0.0)),
                       actuator=_pick(ActuatorSettings, sets), sensors=_pick(SensorSettings, sets),
                       actuator_force_limit=float(sets.get("actuator_force_limit",
                                                           LoopSettings().actuator_force_limit)))
