"""The roads of a Baja SAE course: jump, log, whoops, pothole and drop (no ROS imports).

Each is laid out along the road in m and driven at vehicle_speed (the plant's setting of the same name, so the
rear wheels of a half or full car meet it wheelbase / vehicle_speed later): height(t) = shape(x) with
x = vehicle_speed (t - start_time), 0 before start_time. Every interval is closed at its start and open at its
end, so at a true step (the jump's lip, the pothole's edges, the drop; the jump's face with jump_face_length 0)
the height is the new level from that distance on. The plant holds the road linear between its samples, so a step
reaches the wheel as a one-step ramp, and a step up meets the tire's damper at ct h / dt: the jump's landing has a
sloped face, so that a wheel flying over it does not touch it through the damper alone. Whether a wheel clears a
gap or leaves the road is the plant's business, not the road's: a gap is the ground level.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quartercar_common.settings import POSITIVE, Settings, setting
from road_profile.iso8608 import vehicle_speed
from road_profile.roads import ProfileError

# Upper bounds of the settings: a value past them is a unit slip (mm for m), not a course.
MAX_HEIGHT_M = 2.0
MAX_LENGTH_M = 100.0


def height(default: float, what: str):
    return setting(default, "m", what, **POSITIVE, maximum=MAX_HEIGHT_M)


def length(default: float, what: str, minimum_zero: bool = False):
    bounds = {"minimum": 0.0} if minimum_zero else POSITIVE
    return setting(default, "m", what, **bounds, maximum=MAX_LENGTH_M)


def start_time(what: str):
    return setting(0.5, "s", f"when the wheel reaches {what} (x = 0)", minimum=0.0)


class AlongTheRoad:
    """A road of `Parameters` with start_time and vehicle_speed: height(t) is shape(x), x the distance (m) driven
    since start_time; 0 before it."""

    Parameters: type
    size: str   # the setting that is the feature's height or depth: its peak_height()

    def __init__(self, parameters):
        self.parameters = parameters

    def peak_height(self) -> float:
        return getattr(self.parameters, self.size)

    def height(self, t: np.ndarray) -> np.ndarray:
        p = self.parameters
        distance = p.vehicle_speed * (np.asarray(t, dtype=float) - p.start_time)
        return np.where(distance >= 0.0, self.shape(np.maximum(distance, 0.0)), 0.0)

    def shape(self, x: np.ndarray) -> np.ndarray:
        raise NotImplementedError


@dataclass(frozen=True)
class JumpParameters(Settings):
    error = ProfileError
    start_time: float = start_time("the take-off ramp's foot")
    vehicle_speed: float = vehicle_speed()
    jump_ramp_height: float = height(0.3, "the take-off lip's height above the ground, also the landing's top")
    jump_ramp_length: float = length(2.5, "the take-off ramp, a straight slope from the ground to its lip")
    jump_gap_length: float = length(2.0, "ground level between the lip and the landing's face (0: none)",
                                    minimum_zero=True)
    jump_face_length: float = length(0.5, "the landing's face, a straight slope from the gap up to its top "
                                     "(0: a vertical face)", minimum_zero=True)
    jump_landing_length: float = length(3.0, "the landing, a straight slope from its top down to the ground")


class Jump(AlongTheRoad):
    """A ramp jump: take-off ramp up to its lip, a gap at ground level, a landing's face up and its slope down."""

    Parameters = JumpParameters
    size = "jump_ramp_height"

    def shape(self, x):
        p = self.parameters
        h, face = p.jump_ramp_height, p.jump_face_length
        gap_end = p.jump_ramp_length + p.jump_gap_length
        top = gap_end + face
        landing = (x - top) / p.jump_landing_length  # the share of the landing behind
        rising = h * (x - gap_end) / face if face > 0.0 else np.zeros_like(x)
        return np.select([x < p.jump_ramp_length, x < gap_end, x < top, landing < 1.0],
                         [h * x / p.jump_ramp_length, 0.0, rising, h * (1.0 - landing)], 0.0)


LOG_SHAPES = ("circular_arc", "half_cosine")


@dataclass(frozen=True)
class LogParameters(Settings):
    error = ProfileError
    start_time: float = start_time("the obstacle")
    vehicle_speed: float = vehicle_speed()
    log_height: float = height(0.1, "the obstacle's top above the ground")
    log_length: float = length(0.3, "its length along the road, where it meets the ground")
    log_shape: str = setting("circular_arc", "", "circular_arc (a log's section, at most a semicircle) or "
                             "half_cosine (log_height sin(pi x / log_length))", choices=LOG_SHAPES)

    def __post_init__(self):
        super().__post_init__()
        if self.log_shape == "circular_arc" and self.log_height > self.log_length / 2.0:
            raise ProfileError(f"log_height must be <= log_length / 2 = {self.log_length / 2.0:g} m for a "
                               f"circular_arc (a semicircle at most), got {self.log_height}")


class Log(AlongTheRoad):
    """A log or a rock: a short obstacle of log_height over log_length, a circular arc or half a cosine."""

    Parameters = LogParameters
    size = "log_height"

    def shape(self, x):
        p = self.parameters
        h, half = p.log_height, p.log_length / 2.0
        if p.log_shape == "circular_arc":
            radius = (half * half + h * h) / (2.0 * h)   # the circle through both ends and the top
            top = np.sqrt(np.maximum(radius * radius - (x - half) ** 2, 0.0)) - (radius - h)
        else:
            top = h * np.sin(math.pi * np.clip(x / p.log_length, 0.0, 1.0))
        return np.where(x < p.log_length, np.maximum(top, 0.0), 0.0)


@dataclass(frozen=True)
class WhoopsParameters(Settings):
    error = ProfileError
    start_time: float = start_time("the first bump")
    vehicle_speed: float = vehicle_speed()
    whoops_count: int = setting(6, "", "bumps in the series", minimum=1, maximum=1000)
    whoops_height: float = height(0.2, "each bump's crest above the ground")
    whoops_spacing: float = length(3.0, "crest to crest, also each bump's length (they touch)")


class Whoops(AlongTheRoad):
    """Whoops: whoops_count bumps of whoops_height (1 - cos each), whoops_spacing apart, end to end."""

    Parameters = WhoopsParameters
    size = "whoops_height"

    def shape(self, x):
        p = self.parameters
        bumps = 0.5 * p.whoops_height * (1.0 - np.cos(2.0 * math.pi * x / p.whoops_spacing))
        return np.where(x < p.whoops_count * p.whoops_spacing, bumps, 0.0)


@dataclass(frozen=True)
class PotholeParameters(Settings):
    error = ProfileError
    start_time: float = start_time("the pothole")
    vehicle_speed: float = vehicle_speed()
    pothole_depth: float = height(0.1, "its bottom below the ground")
    pothole_length: float = length(0.6, "its length along the road, between its two vertical edges")


class Pothole(AlongTheRoad):
    """A pothole: a step down of pothole_depth, flat for pothole_length, a step back up."""

    Parameters = PotholeParameters
    size = "pothole_depth"

    def shape(self, x):
        p = self.parameters
        return np.where(x < p.pothole_length, -p.pothole_depth, 0.0)


@dataclass(frozen=True)
class DropParameters(Settings):
    error = ProfileError
    start_time: float = start_time("the drop")
    vehicle_speed: float = vehicle_speed()
    drop_height: float = height(0.2, "the step down; the ground stays at -drop_height after it")


class Drop(AlongTheRoad):
    """A drop: a step down of drop_height at start_time, the lower ground held to the end."""

    Parameters = DropParameters
    size = "drop_height"

    def shape(self, x):
        return np.full_like(x, -self.parameters.drop_height)
