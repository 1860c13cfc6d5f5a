"""Road height profiles x3(t) in metres (no ROS imports).

Every profile is 0 before start_time and is a pure function of time, so the
road node can answer for any step and a recorded run can be regenerated.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quartercar_common.settings import POSITIVE, Settings, setting
from road_profile import chirp
from road_profile.iso8608 import CLASSES, ISO8608, class_index, iso8608_road
from road_profile.road_file import AXES, FILE, road_file

PROFILES = ("step", "sine", "ramp-step-ramp", "bump", *chirp.SWEEP_PROFILES, ISO8608, FILE)
# Profiles whose heights stay within +-amplitude (iso8608 and file take theirs from the class or the file).
SHAPED = ("step", "sine", "ramp-step-ramp", "bump", *chirp.SWEEP_PROFILES)
RECORDED = "recorded"  # the road of an earlier run, replayed sample by sample (see TabulatedRoad)


class ProfileError(ValueError):
    """A road setting is invalid; the message names it and says why."""


@dataclass(frozen=True)
class RoadSettings(Settings):
    """Shape parameters; amplitude and frequency follow the report where it states them."""

    error = ProfileError
    profile: str = setting("step", "", "road shape", choices=(*PROFILES, RECORDED), read_only=True)
    amplitude: float | None = setting(None, "m", "height of the profile; unset: the profile's default")
    frequency: float = setting(1.0, "Hz", "sine only", **POSITIVE)
    start_time: float = setting(0.5, "s", "when the profile departs from 0", minimum=0.0)
    ramp_duration: float = setting(0.5, "s", "ramp-step-ramp: each ramp", **POSITIVE)
    hold_duration: float = setting(2.0, "s", "ramp-step-ramp: the plateau between ramps", minimum=0.0)
    bump_length: float = setting(0.5, "s", "bump: its duration at the vehicle's speed", **POSITIVE)
    bump_shape: str = setting("one_minus_cos", "", "bump: its shape", choices=("one_minus_cos", "half_sine"))
    # Roads along a distance (iso8608, file): distance = vehicle_speed (t - start_time); see iso8608.py, road_file.py
    vehicle_speed: float = setting(10.0, "m/s", "iso8608, file with road_file_axis distance", **POSITIVE)
    road_class: str = setting("C", "", "iso8608: ISO 8608 class A..H")
    seed: int = setting(0, "", "iso8608: the random phases' seed", minimum=0)
    road_file: str = setting("", "", "file: CSV of (time or distance, height) rows")
    road_file_axis: str = setting("time", "", "file: first column is time (s) or distance (m)", choices=AXES)
    # chirp and multisine (chirp.py): roads for frequency-response measurements
    chirp_start_frequency: float = setting(0.5, "Hz", "chirp: first frequency")
    chirp_end_frequency: float = setting(20.0, "Hz", "chirp: last frequency")
    chirp_duration: float = setting(20.0, "s", "chirp: the sweep's length; 0 after it")
    chirp_method: str = setting("linear", "", "chirp: linear or logarithmic")
    multisine_period: float = setting(4.0, "s", "multisine: every tone is a whole multiple of 1/period")
    multisine_min_frequency: float = setting(0.25, "Hz", "multisine: lowest tone")
    multisine_max_frequency: float = setting(25.0, "Hz", "multisine: highest tone")
    multisine_tones: int = setting(30, "", "multisine: log-spaced tones between min and max (fewer once rounded "
                                   "to harmonics)")
    multisine_frequencies: str = setting("", "Hz", "multisine: comma-separated; overrides min/max/tones when set")

    DEFAULT_AMPLITUDE = {"step": 0.05, "sine": 0.05, "ramp-step-ramp": 0.075, "bump": 0.05,
                         **chirp.DEFAULT_AMPLITUDE}

    def __post_init__(self):
        if self.amplitude is None:
            default = 0.0 if self.profile == RECORDED else self.DEFAULT_AMPLITUDE.get(self.profile, 0.0)
            object.__setattr__(self, "amplitude", default)
        super().__post_init__()
        try:
            chirp.check(self)
            object.__setattr__(self, "road_class", CLASSES[class_index(self.road_class)])
        except ValueError as error:
            raise ProfileError(str(error)) from None

    @property
    def is_step_like(self) -> bool:
        """Profiles that rise to a plateau, on which step metrics are defined."""
        return self.profile in ("step", "ramp-step-ramp")

    @property
    def plateau_end(self) -> float:
        """When a step-like road leaves its plateau (s): ramp-step-ramp's down-ramp; inf for the others."""
        if self.profile == "ramp-step-ramp":
            return self.start_time + self.ramp_duration + self.hold_duration
        return math.inf


def surface(settings: RoadSettings):
    """The road behind an iso8608 or file profile (None for the others). Builds the realization or
    reads the file, so a node calls it at start-up to fail there on a bad file."""
    if settings.profile == ISO8608:
        return iso8608_road(settings.road_class, settings.seed)
    if settings.profile == FILE:
        return road_file(settings.road_file)
    return None


def _surface_height(settings: RoadSettings, t: np.ndarray) -> np.ndarray:
    """x3 of iso8608 or file at t since start_time: 0 before it; iso8608 is shifted to start at 0."""
    road = surface(settings)
    along = np.maximum(t, 0.0)
    if settings.profile == ISO8608:
        heights = road.height(settings.vehicle_speed * along) - road.height_at_start_m
    else:
        heights = road.height(along if settings.road_file_axis == "time" else settings.vehicle_speed * along)
    return np.where(t >= 0.0, heights, 0.0)


def road_height(settings: RoadSettings, time) -> np.ndarray | float:
    """x3 at time (scalar or array, seconds)."""
    t = np.asarray(time, dtype=float) - settings.start_time
    if settings.profile in (ISO8608, FILE):
        y = _surface_height(settings, t)
        return float(y) if np.ndim(y) == 0 else y
    h = settings.amplitude
    if settings.profile == "step":
        y = np.where(t >= 0.0, h, 0.0)
    elif settings.profile == "sine":
        y = np.where(t >= 0.0, h * np.sin(2.0 * math.pi * settings.frequency * t), 0.0)
    elif settings.profile in chirp.SWEEP_PROFILES:
        y = chirp.sweep_height(settings, t)
    elif settings.profile == "ramp-step-ramp":
        # Trapezoid: ramp up to h, hold, ramp back down (the report gives only its mean height).
        r, hold = settings.ramp_duration, settings.hold_duration
        up = np.clip(t / r, 0.0, 1.0)
        down = np.clip((t - r - hold) / r, 0.0, 1.0)
        y = h * (up - down)
    else:  # bump
        phase = np.clip(t / settings.bump_length, 0.0, 1.0)
        inside = (t >= 0.0) & (t <= settings.bump_length)
        shape = 0.5 * (1.0 - np.cos(2.0 * math.pi * phase)) if settings.bump_shape == "one_minus_cos" \
            else np.sin(math.pi * phase)
        y = np.where(inside, h * shape, 0.0)
    return float(y) if np.ndim(y) == 0 else y


class TabulatedRoad:
    """A road given as samples (time, height), linear in between: the plant's own first-order hold,
    so replaying a recorded road at the same time step reproduces it exactly. Held outside the table."""

    def __init__(self, time_s, height_m):
        time_s, height_m = np.asarray(time_s, dtype=float), np.asarray(height_m, dtype=float)
        if time_s.ndim != 1 or time_s.shape != height_m.shape or time_s.size == 0:
            raise ProfileError("a tabulated road needs matching, non-empty time and height columns")
        if not (np.all(np.isfinite(time_s)) and np.all(np.isfinite(height_m))):
            raise ProfileError("a tabulated road must be finite")
        if np.any(np.diff(time_s) <= 0):
            raise ProfileError("a tabulated road's times must increase")
        self.time_s, self.height_m = time_s, height_m

    def height(self, time):
        y = np.interp(time, self.time_s, self.height_m)
        return float(y) if np.ndim(y) == 0 else y
