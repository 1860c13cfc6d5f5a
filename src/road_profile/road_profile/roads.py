"""The one road interface, and the registry of roads (entry-point group ``quartercar.roads``). No ROS imports.

A road is a class with two members::

    @dataclass(frozen=True)
    class BumpsParameters:              # its fields become the road node's ROS parameters (--set NAME=VALUE)
        height: float = field(default=0.02, metadata={"unit": "m", "description": "...", "range": (0.0, None)})

    class Bumps:
        Parameters = BumpsParameters
        def __init__(self, parameters): ...             # raise ValueError naming a bad parameter
        def height(self, t: np.ndarray) -> np.ndarray:  # t: seconds from the run's start; heights in m

registered in its distribution's entry points::

    entry_points={"quartercar.roads": ["bumps = my_roads:Bumps"]}

Optional members, each with a default here (see `plateau`, `steady_frequency`, `peak_height`): ``plateau()``
(a Plateau: the road rises to a height and holds it, so the step metrics are defined on it; default None),
``steady_frequency()`` (Hz, a road that is one sine: the metrics' steady amplitude ratio; default None) and
``peak_height()`` (m, the size of the road's shape: the PID start-up check steps the road by it; default 0,
no check).
A field may use quartercar_common.settings.setting() for the metadata (unit, description, bounds, choices).
"""
from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import numpy as np

from quartercar_common import registry
from quartercar_common.settings import SettingSpec

GROUP = "quartercar.roads"
# The road of an earlier run, replayed sample by sample (road_profile.recorded): chosen by `--road-from`, not by
# name, so it is no registered road.
RECORDED = "recorded"
# Declared by the road node for every road, besides the profile and the road's own Parameters.
TRACK = SettingSpec("track", str, "", description="one side's road of a full car: left or right ('' the one road)",
                    choices=("", "left", "right"), read_only=True)


class ProfileError(ValueError):
    """A road setting is invalid; the message names it and says why."""


class RoadNotFound(registry.NotRegistered, ProfileError):
    """No installed distribution registers a road of that name."""


class Plateau(NamedTuple):
    """A road that rises to height_m from start_s and holds it until end_s (inf: to the end)."""

    height_m: float
    start_s: float
    end_s: float


@functools.cache
def road_names() -> tuple[str, ...]:
    """Every registered road (ours and other distributions'), sorted: what --profile accepts."""
    return tuple(registry.registered(GROUP))


def road_class(profile: str) -> type:
    """The class registered as `profile` (or the replay of a recording); RoadNotFound lists the names there are."""
    if profile == RECORDED:
        from road_profile.recorded import RecordedRoad  # noqa: PLC0415 - no registered name

        return RecordedRoad
    if not isinstance(profile, str) or profile not in road_names():
        raise RoadNotFound(f"profile must be one of {', '.join(road_names())}, got {profile!r}")
    cls = registry.load(GROUP, profile, RoadNotFound, "road")
    if not isinstance(getattr(cls, "Parameters", None), type) or not callable(getattr(cls, "height", None)):
        raise TypeError(f"road {profile!r} ({registry.registered(GROUP)[profile].value}) needs a Parameters "
                        "dataclass and height(t)")
    return cls


def parameter_specs(profile: str) -> tuple[SettingSpec, ...]:
    """The specs of the road's own Parameters."""
    return registry.parameter_specs(road_class(profile))


def road_node_specs(profile: str) -> tuple[SettingSpec, ...]:
    """Every parameter the road node declares for `profile`: the profile, the road's Parameters, its timing
    (mode, time_step, as the plant's), track and its preview (preview.py). The one list: the node declares these,
    --set is routed by it."""
    from quartercar_plant.stepping import LoopSettings  # noqa: PLC0415 - the plant's rules of mode and time_step
    from road_profile.preview import PreviewSettings  # noqa: PLC0415 - it imports this module

    choice = SettingSpec("profile", str, "step", description="road shape (a registered road)",
                         choices=(*road_names(), RECORDED), read_only=True)
    return (choice, *parameter_specs(profile), LoopSettings.spec("mode"), LoopSettings.spec("time_step"), TRACK,
            *PreviewSettings.specs())


def make_road(profile: str = "step", **values):
    """The road `profile` with these parameters (the others at their defaults); ProfileError names a parameter
    the road does not have, or one whose value it refuses, and says why."""
    known = {spec.name for spec in parameter_specs(profile)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ProfileError(f"road {profile!r} has no parameter {unknown[0]!r}; its parameters: "
                           f"{', '.join(sorted(known)) or 'none'}")
    return pick_road(profile, values)


def pick_road(profile: str, values: dict):
    """The road `profile` from the entries of `values` that name its parameters (the others are ignored)."""
    cls = road_class(profile)
    try:
        return cls(registry.make_parameters(cls, values, ProfileError))
    except ProfileError:
        raise
    except (ValueError, TypeError) as error:  # a user's road refusing a value: one line, in its words
        raise ProfileError(f"road {profile!r}: {error}") from None


def parameter_values(road) -> dict:
    """The road's parameters by name, as its node declares them (its Parameters dataclass as a dict)."""
    return dataclasses.asdict(road.parameters)


def road_height(road, time) -> np.ndarray | float:
    """The road's height at `time` (a scalar or an array of seconds): a float for a scalar."""
    t = np.asarray(time, dtype=float)
    heights = np.asarray(road.height(t.reshape(1) if t.ndim == 0 else t), dtype=float)
    return float(heights.reshape(-1)[0]) if t.ndim == 0 else heights


def plateau(road) -> Plateau | None:
    """The road's plateau (its optional `plateau()`), None for a road that has none."""
    method = getattr(road, "plateau", None)
    return None if method is None else method()


def steady_frequency(road) -> float | None:
    """The frequency of a road that is one sine (its optional `steady_frequency()`), else None."""
    method = getattr(road, "steady_frequency", None)
    return None if method is None else method()


def peak_height(road) -> float:
    """The size of the road's shape in m (its optional `peak_height()`), 0.0 for a road that does not say."""
    method = getattr(road, "peak_height", None)
    return 0.0 if method is None else float(method())


def describe(profile: str) -> dict:
    """Plain data for `quartercar roads --json`: name, class, distribution, description and the parameters."""
    point = registry.registered(GROUP)[profile]
    cls = road_class(profile)
    return {"name": profile, "class": point.value, "distribution": registry.distribution(point),
            "description": (cls.__doc__ or "").strip().splitlines()[0] if cls.__doc__ else "",
            "parameters": [spec.as_dict() for spec in parameter_specs(profile)]}
