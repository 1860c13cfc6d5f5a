"""The built-in roads of a plain shape: step, sine, ramp-step-ramp and bump (no ROS imports).

Each is 0 before its start_time and a pure function of time, so the road node can answer for any step and a
recorded run can be regenerated. Their amplitudes follow the report where it states them. The other built-in
roads: chirp and multisine (chirp.py), iso8608 (iso8608.py), file (road_file.py); the interface: roads.py.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quartercar_common.settings import POSITIVE, Settings, setting
from road_profile.roads import Plateau, ProfileError


def amplitude(default: float, what: str = "height of the profile"):
    return setting(default, "m", what)


def start_time():
    return setting(0.5, "s", "when the profile departs from 0", minimum=0.0)


class Shaped:
    """A road of `Parameters` with an amplitude and a start_time: height(t) is shape(t - start_time)."""

    Parameters: type

    def __init__(self, parameters):
        self.parameters = parameters

    def height(self, t: np.ndarray) -> np.ndarray:
        return self.shape(np.asarray(t, dtype=float) - self.parameters.start_time)

    def shape(self, t: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def peak_height(self) -> float:
        return self.parameters.amplitude


@dataclass(frozen=True)
class StepParameters(Settings):
    error = ProfileError
    amplitude: float = amplitude(0.05)
    start_time: float = start_time()


class Step(Shaped):
    """A step of amplitude m at start_time, held to the end."""

    Parameters = StepParameters

    def shape(self, t):
        return np.where(t >= 0.0, self.parameters.amplitude, 0.0)

    def plateau(self) -> Plateau:
        return Plateau(self.parameters.amplitude, self.parameters.start_time, math.inf)


@dataclass(frozen=True)
class SineParameters(Settings):
    error = ProfileError
    amplitude: float = amplitude(0.05)
    frequency: float = setting(1.0, "Hz", "the sine's frequency", **POSITIVE)
    start_time: float = start_time()


class Sine(Shaped):
    """amplitude sin(2 pi frequency (t - start_time)) from start_time."""

    Parameters = SineParameters

    def shape(self, t):
        p = self.parameters
        return np.where(t >= 0.0, p.amplitude * np.sin(2.0 * math.pi * p.frequency * t), 0.0)

    def steady_frequency(self) -> float:
        return self.parameters.frequency


@dataclass(frozen=True)
class RampStepRampParameters(Settings):
    error = ProfileError
    amplitude: float = amplitude(0.075, "height of the plateau (the report's mean bump height)")
    start_time: float = start_time()
    ramp_duration: float = setting(0.5, "s", "each ramp", **POSITIVE)
    hold_duration: float = setting(2.0, "s", "the plateau between the ramps", minimum=0.0)


class RampStepRamp(Shaped):
    """A trapezoid: ramp up to amplitude, hold, ramp back down (the report gives only its mean height)."""

    Parameters = RampStepRampParameters

    def shape(self, t):
        p = self.parameters
        r, hold = p.ramp_duration, p.hold_duration
        up = np.clip(t / r, 0.0, 1.0)
        down = np.clip((t - r - hold) / r, 0.0, 1.0)
        return p.amplitude * (up - down)

    def plateau(self) -> Plateau:
        """The step metrics' plateau: from the start of the up-ramp to the start of the down-ramp."""
        p = self.parameters
        return Plateau(p.amplitude, p.start_time, p.start_time + p.ramp_duration + p.hold_duration)


@dataclass(frozen=True)
class BumpParameters(Settings):
    error = ProfileError
    amplitude: float = amplitude(0.05)
    start_time: float = start_time()
    bump_length: float = setting(0.5, "s", "its duration at the vehicle's speed", **POSITIVE)
    bump_shape: str = setting("one_minus_cos", "", "its shape", choices=("one_minus_cos", "half_sine"))


class Bump(Shaped):
    """One bump of height amplitude, bump_length long, then flat road."""

    Parameters = BumpParameters

    def shape(self, t):
        p = self.parameters
        phase = np.clip(t / p.bump_length, 0.0, 1.0)
        inside = (t >= 0.0) & (t <= p.bump_length)
        shape = 0.5 * (1.0 - np.cos(2.0 * math.pi * phase)) if p.bump_shape == "one_minus_cos" \
            else np.sin(math.pi * phase)
        return np.where(inside, p.amplitude * shape, 0.0)
