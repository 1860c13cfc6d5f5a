"""Entry-point registries: what users add (controllers, roads, metrics), found by entry-point group.

A distribution registers a thing with one line in its entry points, ``NAME = module:attribute`` in the group;
nothing in this project is edited. No ROS imports.
"""
from __future__ import annotations

import dataclasses
import functools
from importlib.metadata import EntryPoint, entry_points

from quartercar_common.settings import SettingError, Settings, SettingSpec


class NotRegistered(LookupError):
    """No installed distribution registers that name in the group."""


@functools.cache
def _points(group: str) -> tuple[EntryPoint, ...]:
    # importlib.metadata rereads every installed distribution's metadata on each call, and one run asks
    # many times; what is installed does not change while a process runs.
    return tuple(entry_points(group=group))


def registered(group: str) -> dict[str, EntryPoint]:
    """Every entry point of the group, by name, sorted by name (read once per process)."""
    return {point.name: point for point in sorted(_points(group), key=lambda p: p.name)}


def in_file_order(group: str, first: str) -> dict[str, EntryPoint]:
    """The group's entry points: distribution `first`'s in the order its entry points list them, then every
    other's sorted by name (for things whose order matters, such as metrics that refine earlier ones)."""
    points = _points(group)
    own = [p for p in points if distribution(p) == first]
    return {p.name: p for p in [*own, *sorted((p for p in points if p not in own), key=lambda p: p.name)]}


def load(group: str, name: str, error: type[LookupError] = NotRegistered, what: str = "entry"):
    """The object registered as `name`; `error` names the group and lists the names there are."""
    points = registered(group)
    if name not in points:
        raise error(f"no {what} {name!r} is registered (entry points {group}); "
                    f"registered: {', '.join(points) or 'none'}")
    return points[name].load()


def distribution(point: EntryPoint) -> str:
    """The name of the distribution that registers `point` ("" if unknown)."""
    return point.dist.name if point.dist else ""


def parameter_specs(cls: type) -> tuple[SettingSpec, ...]:
    """The specs of a registered class's Parameters dataclass: a Settings one's, or a plain dataclass's fields
    (metadata unit, description, range...)."""
    parameters = cls.Parameters
    if issubclass(parameters, Settings):
        return parameters.specs()
    return tuple(SettingSpec.of(f) for f in dataclasses.fields(parameters))


def make_parameters(cls: type, values: dict, error: type[ValueError] = SettingError):
    """The class's Parameters from the entries of `values` that name its fields (the others are ignored); a
    plain dataclass's values are checked here by their specs, `error` naming the parameter and the rule."""
    specs = parameter_specs(cls)
    chosen = {spec.name: values[spec.name] for spec in specs if spec.name in values}
    if not issubclass(cls.Parameters, Settings):
        chosen = {spec.name: spec.check(chosen.get(spec.name, spec.default), error) for spec in specs}
    return cls.Parameters(**chosen)
