"""What plant_node declares its parameters from: one source for the node and for a Scenario's routing of --set.
No ROS imports."""
from __future__ import annotations

from quartercar_plant.actuator import ActuatorSettings
from quartercar_plant.model import QuarterCarParameters
from quartercar_plant.sensors import SensorSettings
from quartercar_plant.stepping import LoopSettings
from quartercar_plant.vehicles import ModelSettings, VehicleParameters

# A model's physical parameters: only the chosen model's are declared (a quarter car has no pitch inertia).
PHYSICAL_PARAMETERS = {"quarter": QuarterCarParameters, "half": VehicleParameters, "full": VehicleParameters}
# Declared whatever the model.
PLANT_SETTINGS = (ModelSettings, LoopSettings, ActuatorSettings, SensorSettings)


def declared_settings(model: str | None = None) -> tuple[type, ...]:
    """The settings classes plant_node declares its parameters from for `model`, or for any model (None)."""
    physical = (PHYSICAL_PARAMETERS[model],) if model else tuple(dict.fromkeys(PHYSICAL_PARAMETERS.values()))
    return (*PLANT_SETTINGS, *physical)
