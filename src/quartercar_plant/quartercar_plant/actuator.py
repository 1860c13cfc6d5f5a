"""The actuator between the command and the masses: lag, rate limit, force limit (no ROS imports).

Off by default (time_constant 0, rate_limit 0): the command passes unchanged, as the
ideal actuator of the report. On, the force f follows the command u held over each
step through a first-order lag tau f' = u - f (the MathWorks active-suspension example
uses 1/(s/60 + 1), tau = 1/60 s), discretized exactly: f[k+1] = a f[k] + (1 - a) u[k],
a = exp(-dt/tau). The plant is given the mean of f over the step (the same impulse as the
continuous lag), so its own zero-order hold on the force stays exact. A rate limit bounds
|f'| by rate_limit: alone, f ramps at that rate to the command (mean exact); with the lag, a
lag step faster than the rate is cut to the rate (f then moves linearly, its mean is the
midpoint). The force limit clamps f.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from quartercar_common.settings import Settings, SettingSpec, setting

TIME_STEP = SettingSpec("time_step", float, 1e-3, "s", minimum=0.0, exclusive_minimum=True)


@dataclass(frozen=True)
class ActuatorSettings(Settings):
    actuator_time_constant: float = setting(0.0, "s", "first-order lag; 0 = none (1/60 s in the MathWorks example)",
                                            minimum=0.0, read_only=True)
    actuator_rate_limit: float = setting(0.0, "N/s", "|dF/dt| bound; 0 = none", minimum=0.0, read_only=True)

    @property
    def active(self) -> bool:
        return self.actuator_time_constant > 0 or self.actuator_rate_limit > 0


class Actuator:
    """Turns the command held over a step into the force applied over it."""

    def __init__(self, settings: ActuatorSettings | None = None, time_step: float = 1e-3,
                 force_limit: float = math.inf):
        self.settings = settings or ActuatorSettings()
        self.time_step = TIME_STEP.check(time_step)
        self.force_limit = float(force_limit)
        tau = self.settings.actuator_time_constant
        self.decay = math.exp(-self.time_step / tau) if tau > 0 else 0.0
        self.reset()

    def reset(self, force: float = 0.0) -> None:
        self.force = float(force)  # f at the current step boundary, N

    def step(self, command: float) -> float:
        """Advance one step with the command held; return the mean force over the step."""
        f, dt, s = self.force, self.time_step, self.settings
        rate = s.actuator_rate_limit
        if s.actuator_time_constant > 0:
            a = self.decay
            target = a * f + (1.0 - a) * command
            mean = command + (f - command) * (1.0 - a) * s.actuator_time_constant / dt
            if rate > 0 and abs(target - f) > rate * dt:  # the lag would be faster than the rate allows
                target = f + math.copysign(rate * dt, target - f)
                mean = 0.5 * (f + target)
        elif rate > 0:
            # f ramps at the full rate towards the command and stops there: the exact mean of that path
            change = command - f
            ramp_time = min(abs(change) / rate, dt)
            target = f + math.copysign(rate * ramp_time, change)
            mean = target - (target - f) * ramp_time / (2.0 * dt)
        else:
            target = mean = command
        limit = self.force_limit
        self.force = min(max(target, -limit), limit)
        return min(max(mean, -limit), limit)
