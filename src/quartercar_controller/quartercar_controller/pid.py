"""Discrete PID for the suspension actuator (no ROS imports).

Parallel form u = kp e + ki integral(e) + kd D, with D a first-order filtered
derivative N s / (s + N). Both the integrator and the filter use backward
Euler, so the update at t_k uses e_k (no one-step delay) and stays stable for
any N dt. The error is setpoint - measurement: with measurement x1 and a
positive force pushing the body up, this is negative feedback.
"""
from __future__ import annotations

from dataclasses import dataclass

from quartercar_common.settings import POSITIVE, SettingError, Settings, SettingSpec, setting, with_defaults
from quartercar_controller.interface import State

MEASUREMENTS = ("body_displacement", "suspension_deflection")
MEASURED_SYMBOL = {"body_displacement": "x1", "suspension_deflection": "x1 − x2"}  # in labels
CONTROL_TIME_STEP = SettingSpec("time_step", float, 1e-3, "s", "the period the controller runs at", **POSITIVE)
ANTI_WINDUP_MODES = ("clamping", "back_calculation", "none")


class GainError(SettingError):
    """A controller setting is invalid; the message names it and says why."""


@dataclass(frozen=True)
class PidSettings(Settings):
    """Gains and options. Defaults are the report's PID: kp 2044, ki 29116, kd 500."""

    error = GainError
    kp: float = setting(2044.0, "N/m", "proportional gain", minimum=0.0)
    ki: float = setting(29116.0, "N/(m s)", "integral gain", minimum=0.0)
    kd: float = setting(500.0, "N s/m", "derivative gain", minimum=0.0)
    derivative_filter: float = setting(100.0, "rad/s", "N of the derivative filter N s/(s+N); Simulink's default",
                                       **POSITIVE)
    output_limit: float = setting(10000.0, "N", "symmetric actuator limit", **POSITIVE)
    anti_windup: str = setting("clamping", "", "integrator handling at the output limit", choices=ANTI_WINDUP_MODES)
    back_calculation_gain: float = setting(1.0, "1/s", "only for anti_windup back_calculation", minimum=0.0)
    measurement: str = setting("body_displacement", "", "the regulated value: x1, or x1 - x2 as in the report",
                               choices=MEASUREMENTS)
    setpoint: float = setting(0.0, "m", "the measurement's target")
    bumpless: bool = setting(True, "", "on standby the integrator follows the applied force (bumpless switch)")


def measured_value(measurement: str, body_displacement: float, wheel_displacement: float) -> float:
    if measurement == "body_displacement":
        return body_displacement
    return body_displacement - wheel_displacement


class PidController:
    """The report's PID (kp 2044, ki 29116, kd 500) on body displacement or suspension deflection.

    Stateful discrete PID. Call update() once per control period (or command(state), the controller
    interface's name for it)."""

    Parameters = PidSettings

    @staticmethod
    def label(settings: PidSettings) -> str:
        """The terms it has and their gains, 'PID 2044/29116/500' (and the measurement unless x1)."""
        gains = [(term, gain) for term, gain in (("P", settings.kp), ("I", settings.ki), ("D", settings.kd)) if gain]
        text = f"{''.join(term for term, _ in gains) or 'PID'} {'/'.join(f'{gain:g}' for _, gain in gains) or '0'}"
        if settings.measurement != "body_displacement":
            text += f", on {MEASURED_SYMBOL[settings.measurement]}"
        return text

    def __init__(self, settings: PidSettings | None = None, time_step: float = 1e-3):
        self.settings = settings or self.Parameters()
        self.time_step = CONTROL_TIME_STEP.check(time_step, GainError)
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

    # the controller interface (interface.py)
    set_parameters = update_settings

    def set_control_period(self, seconds: float) -> None:
        """A slower controller integrates and differentiates over its own period."""
        self.time_step = CONTROL_TIME_STEP.check(seconds, GainError)

    def command(self, state: State) -> float:
        return self.update(state.x1, state.x2)

    def standby(self, state: State, applied_force: float) -> float:
        if self.settings.bumpless:
            return self.follow(applied_force, state.x1, state.x2)
        self.reset()  # naive: an inactive controller holds no state, as a fresh activation would
        return self.update(state.x1, state.x2)


# The report's controllers (its tables): one PID with its gains as defaults.
PSettings = with_defaults(PidSettings, "PSettings", "The report's P: kp 2044 N/m.", ki=0.0, kd=0.0)
PiSettings = with_defaults(PidSettings, "PiSettings", "The report's PI: kp 2044 N/m, ki 29116 N/(m s).", kd=0.0)
ReportPidSettings = with_defaults(PidSettings, "ReportPidSettings", "The report's PID as its section 3.5.2 "
                                  "describes it: kp 2044, ki 29116, kd 500 on x1 - x2.",
                                  measurement="suspension_deflection")


class PController(PidController):
    """The report's P controller (kp 2044 N/m): a PID with ki = kd = 0."""

    Parameters = PSettings


class PiController(PidController):
    """The report's PI controller (kp 2044 N/m, ki 29116 N/(m s)): a PID with kd = 0."""

    Parameters = PiSettings


class ReportPidController(PidController):
    """The report's PID as the report describes it: kp 2044, ki 29116, kd 500 on the deflection x1 - x2.

    The `pid` preset measures x1 instead. Holding x1 - x2 at 0 stiffens the suspension, so the body
    follows the road."""

    Parameters = ReportPidSettings

    @staticmethod
    def label(settings: ReportPidSettings) -> str:
        return f"report's PID, on {MEASURED_SYMBOL[settings.measurement]}"
