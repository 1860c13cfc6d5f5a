"""The layouts of the batched engine's compiled loop (batched_kernel.py), without numba: batched.py fills them
and reads the samples before the loop is loaded, or without it."""
from __future__ import annotations

from quartercar_plant.model import STANDARD_GRAVITY

KIND_PASSIVE, KIND_PID, KIND_HOOK, KIND_LQR = 0, 1, 2, 3
# gains columns: passive [force]; PID [kp, ki, kd, filter N, limit, anti-windup, back-calculation gain,
# measurement, setpoint, dt]; hook [form, c_sky, c_ground, blend, semi_active, max damping, limit];
# LQR [k0, k1, k2, k3, limit].
GAIN_COLUMNS = 10
ANTI_WINDUP = {"clamping": 0, "back_calculation": 1, "none": 2}
MEASUREMENT = {"body_displacement": 0, "suspension_deflection": 1}
HOOK_FORM = {"hybrid": 0, "skyhook": 1, "groundhook": 2}
# Trajectory columns, as quartercar_analysis.offline.Trajectory's after its time.
BODY, WHEEL, BODY_VELOCITY, WHEEL_VELOCITY, ACCELERATION, FORCE, COMMAND, ROAD = range(8)
COLUMNS = 8

__all__ = ["ACCELERATION", "ANTI_WINDUP", "BODY", "BODY_VELOCITY", "COLUMNS", "COMMAND", "FORCE", "GAIN_COLUMNS",
           "HOOK_FORM", "KIND_HOOK", "KIND_LQR", "KIND_PASSIVE", "KIND_PID", "MEASUREMENT", "ROAD", "STANDARD_GRAVITY",
           "WHEEL", "WHEEL_VELOCITY"]
