"""Passive suspension: the actuator commands a constant force (0 N by default). No ROS imports."""
from __future__ import annotations

from dataclasses import dataclass

from quartercar_common.settings import Settings, setting
from quartercar_controller.interface import State


@dataclass(frozen=True)
class PassiveSettings(Settings):
    constant_force: float = setting(0.0, "N", "the force commanded whatever the state")


class PassiveController:
    """Commands constant_force in N regardless of the state.

    constant_force = 1500 N reproduces the report's "passive" runs (section 3.5.1),
    which hold a constant actuator force and so end with a steady offset.
    """

    Parameters = PassiveSettings

    @staticmethod
    def label(parameters: PassiveSettings) -> str:
        return f"passive ({parameters.constant_force:g} N)"

    def __init__(self, parameters: PassiveSettings | None = None):
        self.parameters = parameters or PassiveSettings()

    def command(self, state: State | None = None) -> float:
        return self.parameters.constant_force
