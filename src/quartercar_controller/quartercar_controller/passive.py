"""Passive suspension: the actuator commands a constant force (0 N by default). No ROS imports."""
from __future__ import annotations

import math


class PassiveController:
    """Commands constant_force in N regardless of the state.

    constant_force = 1500 N reproduces the report's "passive" runs (§3.5.1),
    which hold a constant actuator force and so end with a steady offset.
    """

    def __init__(self, constant_force: float = 0.0):
        if isinstance(constant_force, bool) or not isinstance(constant_force, (int, float)) \
                or not math.isfinite(constant_force):
            raise ValueError(f"constant_force must be a finite number, got {constant_force!r}")
        self.constant_force = float(constant_force)

    def update(self, body_displacement: float = 0.0, wheel_displacement: float = 0.0) -> float:
        return self.constant_force
