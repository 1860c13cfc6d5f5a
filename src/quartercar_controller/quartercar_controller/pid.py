"""Discrete PID for the suspension actuator (no ROS imports).

Parallel form u = kp e + ki integral(e) + kd D, with D a first-order filtered
derivative N s / (s + N). Both the integrator and the filter use backward
Euler, so the update at t_k uses e_k (no one-step delay) and stays stable for
any N dt. The error is setpoint - measurement: with measurement x1 and a
positive force pushing the body up, this is negative feedback.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from quartercar_common.settings import Settings

MEASUREMENTS = ("body_displacement", "suspension_deflection")
ANTI_WINDUP_MODES = ("clamping", "back_calculation", "none")


class GainError(ValueError):
    """A controller setting is invalid; the message names it and says why."""


def finite_setting(name, value, minimum=None, strictly=False):
    """value as float, or GainError naming the setting (NaN refused; inf allowed unless a minimum binds)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise GainError(f"{name} must be a number, got {type(value).__name__} {value!r}")
    value = float(value)
    if math.isnan(value):
        raise GainError(f"{name} must not be NaN")
    if minimum is not None and (value < minimum or (strictly and value == minimum)):
        raise GainError(f"{name} must be {'>' if strictly else '>='} {minimum:g}, got {value}")
    return value


@dataclass(frozen=True)
class PidSettings(Settings):
    """Gains and options. Defaults are the report's PID: kp 2044, ki 29116, kd 500."""

    kp: float = 2044.0                # N/m
    ki: float = 29116.0               # N/(m s)
    kd: float = 500.0                 # N s/m
    derivative_filter: float = 100.0  # rad/s, N of N s/(s+N); Simulink's default
    output_limit: float = 10000.0     # N, symmetric actuator limit
    anti_windup: str = "clamping"
    back_calculation_gain: float = 1.0  # 1/s, only for back_calculation
    measurement: str = "body_displacement"
    setpoint: float = 0.0             # m

    def __post_init__(self):
        for name in ("kp", "ki", "kd", "back_calculation_gain"):
            object.__setattr__(self, name, finite_setting(name, getattr(self, name), 0.0))
        object.__setattr__(self, "derivative_filter",
                           finite_setting("derivative_filter", self.derivative_filter, 0.0, strictly=True))
        object.__setattr__(self, "output_limit", finite_setting("output_limit", self.output_limit, 0.0, strictly=True))
        object.__setattr__(self, "setpoint", finite_setting("setpoint", self.setpoint))
        if not math.isfinite(self.setpoint):
            raise GainError(f"setpoint must be finite, got {self.setpoint}")
        if self.measurement not in MEASUREMENTS:
            raise GainError(f"measurement must be one of {', '.join(MEASUREMENTS)}, got {self.measurement!r}")
        if self.anti_windup not in ANTI_WINDUP_MODES:
            raise GainError(f"anti_windup must be one of {', '.join(ANTI_WINDUP_MODES)}, got {self.anti_windup!r}")

    def replace(self, **changes) -> PidSettings:
        return PidSettings(**{**self.as_dict(), **changes})


def measured_value(measurement: str, body_displacement: float, wheel_displacement: float) -> float:
    if measurement == "body_displacement":
        return body_displacement
    return body_displacement - wheel_displacement


class PidController:
    """Stateful discrete PID. Call update() once per control period."""

    def __init__(self, settings: PidSettings | None = None, time_step: float = 1e-3):
        self.settings = settings or PidSettings()
        if not (isinstance(time_step, (int, float)) and math.isfinite(time_step) and time_step > 0):
            raise GainError(f"time_step must be > 0, got {time_step!r}")
        self.time_step = float(time_step)
        self.reset()

    def reset(self) -> None:
        self.integral = 0.0       # N, the integral term ki * integral(e)
        self.derivative = 0.0     # m/s, filtered de/dt
        self._previous_error = None
        self.saturated = False

    def update(self, body_displacement: float, wheel_displacement: float = 0.0) -> float:
        """Force in N for the measurement at this step."""
        s, dt = self.settings, self.time_step
        error = s.setpoint - measured_value(s.measurement, body_displacement, wheel_displacement)
        previous = error if self._previous_error is None else self._previous_error  # no kick at start
        n = s.derivative_filter
        self.derivative = (self.derivative + n * (error - previous)) / (1.0 + n * dt)
        self._previous_error = error

        candidate_integral = self.integral + s.ki * error * dt
        unclamped = s.kp * error + candidate_integral + s.kd * self.derivative
        output = min(max(unclamped, -s.output_limit), s.output_limit)
        self.saturated = output != unclamped
        if s.anti_windup == "clamping" and self.saturated and unclamped * error > 0:
            pass  # integrating would push further into the limit: hold the integrator
        elif s.anti_windup == "back_calculation":
            self.integral = candidate_integral + s.back_calculation_gain * (output - unclamped) * dt
        else:
            self.integral = candidate_integral
        return output

    def track(self, applied_force: float, body_displacement: float, wheel_displacement: float = 0.0) -> None:
        """Bumpless transfer: pre-load the integrator so the next output continues applied_force."""
        s = self.settings
        error = s.setpoint - measured_value(s.measurement, body_displacement, wheel_displacement)
        self._previous_error = error
        self.derivative = 0.0
        self.integral = applied_force - s.kp * error if s.ki > 0 else 0.0

    def follow(self, applied_force: float, body_displacement: float, wheel_displacement: float = 0.0) -> float:
        """Output tracking on standby: run the derivative filter on the measurement, but set the
        integrator so that the output equals the force being applied. Returns that force.
        A controller without integral action cannot track: its output is returned unchanged."""
        output = self.update(body_displacement, wheel_displacement)
        if self.settings.ki > 0:
            self.integral += applied_force - output
            return applied_force
        return output

    def update_settings(self, settings: PidSettings) -> None:
        """Change gains live without a bump: keep the integral term as a force."""
        self.settings = settings
