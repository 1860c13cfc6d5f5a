"""Settings dataclasses: each value declared once, with its type, default, unit, range and description.

A field made with :func:`setting` carries its unit, description, bounds, choices and whether it may change
during a run. The same metadata validates the value (:meth:`Settings.__post_init__`, the one validator of
every setting), becomes the node's ROS parameter descriptor (node_support.declare_settings), and is listed
by ``quartercar controllers``. No ROS imports.
"""
from __future__ import annotations

import functools
import math
import sys
from dataclasses import MISSING, asdict, dataclass, field, fields, make_dataclass
from typing import Any


class SettingError(ValueError):
    """A setting is invalid; the message names it and says why."""


POSITIVE = {"minimum": 0.0, "exclusive_minimum": True}  # setting(..., **POSITIVE): a finite number > 0
# rcl reads a number below the smallest normal double (strtod's underflow) as a string: such a value given
# as `-p NAME:=VALUE` or in a params file would reach the node as text, so no float setting takes one.
SMALLEST_NORMAL = sys.float_info.min


def _transportable(name: str, value: float, error: type[ValueError]) -> float:
    if value != 0.0 and abs(value) < SMALLEST_NORMAL:
        raise error(f"{name}={value!r} is below {SMALLEST_NORMAL:.4g} in magnitude, the smallest number ROS "
                    "reads as one (rcl reads it as text)")
    return value


def setting(default, unit: str = "", description: str = "", *, minimum: float | None = None,
            maximum: float | None = None, exclusive_minimum: bool = False, finite: bool = True,
            choices: tuple[str, ...] | None = None, read_only: bool = False):
    """A dataclass field with the metadata that validates and describes it.

    Parameters
    ----------
    default
        The default value; its type (float, int, bool or str) is the setting's type.
    unit
        SI unit of the value ("" for none).
    description
        One line for ``ros2 param describe`` and ``quartercar controllers``.
    minimum, maximum
        Bounds of a number, inclusive unless ``exclusive_minimum``.
    finite
        Refuse +-inf (NaN is always refused).
    choices
        The allowed values of a string.
    read_only
        Fixed once the node runs: ``ros2 param set`` is refused.
    """
    metadata = {"unit": unit, "description": description, "minimum": minimum, "maximum": maximum,
                "exclusive_minimum": exclusive_minimum, "finite": finite, "choices": choices,
                "read_only": read_only}
    return field(default=default, metadata=metadata)


@dataclass(frozen=True)
class SettingSpec:
    """What a setting is: read from a field's metadata (defaults for a plain field)."""

    name: str
    type: type
    default: Any
    unit: str = ""
    description: str = ""
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False
    finite: bool = True
    choices: tuple[str, ...] | None = None
    read_only: bool = False

    @classmethod
    def of(cls, f) -> SettingSpec:
        default = f.default if f.default is not MISSING else f.default_factory()
        # Annotations are strings under `from __future__ import annotations`; "float | None" is a float.
        kind = f.type if isinstance(f.type, type) else {"float": float, "int": int, "bool": bool,
                                                        "str": str}.get(str(f.type).split(" |")[0], type(default))
        meta = {k: v for k, v in f.metadata.items() if k in cls.__dataclass_fields__}
        if "range" in f.metadata:  # a user's shorthand: "range": (minimum, maximum), either may be None
            meta["minimum"], meta["maximum"] = f.metadata["range"]
        return cls(f.name, kind, default, **meta)

    def check(self, value, error: type[ValueError] = SettingError):
        """The value converted to the setting's type, or `error` naming the setting and the rule."""
        name = self.name
        if self.type is bool:
            if not isinstance(value, bool):
                raise error(f"{name} must be true or false, got {value!r}")
            return value
        if self.type is str:
            if not isinstance(value, str):
                raise error(f"{name} must be a string, got {type(value).__name__} {value!r}")
            if self.choices is not None and value not in self.choices:
                raise error(f"{name} must be one of {', '.join(self.choices)}, got {value!r}")
            return value
        low, high = self.minimum, self.maximum
        if low is not None and not self.exclusive_minimum:
            # One message for every way a bounded value can be wrong: "x must be a finite number >= 0 s".
            what = "an integer" if self.type is int else "a finite number" if self.finite else "a number"
            unit = f" {self.unit}" if self.unit else ""
            rule = f"in [{low:g}, {high:g}]" if high is not None else f">= {low:g}{unit}"
            message = f"{name} must be {what} {rule}, got {value!r}"
            if isinstance(value, bool) or not isinstance(value, (int, float)) or (self.type is int and
                                                                                  not isinstance(value, int)):
                raise error(message)
            value = value if self.type is int else _transportable(name, float(value), error)
            if math.isnan(value) or (self.finite and math.isinf(value)) or value < low or (high is not None
                                                                                           and value > high):
                raise error(f"{name} must be in [{low:g}, {high:g}], got {value}" if high is not None else message)
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise error(f"{name} must be a number, got {type(value).__name__} {value!r}")
        if self.type is int:
            if not isinstance(value, int):
                raise error(f"{name} must be an integer, got {value!r}")
        else:
            value = _transportable(name, float(value), error)
        if low is None and high is None and (math.isnan(value) or (self.finite and math.isinf(value))):
            raise error(f"{name} must be a finite number, got {value!r}")
        if math.isnan(value) or (self.finite and math.isinf(value)):
            raise error(f"{name} must be finite, got {value}")
        if low is not None and value <= low:
            raise error(f"{name} must be > {low:g}, got {value}")
        if high is not None and value > high:
            raise error(f"{name} must be <= {high:g}, got {value}")
        return value

    def rule(self) -> str:
        """The allowed values in words: "> 0", "[0, 1]", "one of a, b" ("" for any)."""
        if self.choices is not None:
            return f"one of {', '.join(self.choices)}"
        low, high = self.minimum, self.maximum
        if low is not None and high is not None:
            return f"{'(' if self.exclusive_minimum else '['}{low:g}, {high:g}]"
        if low is not None:
            return f"{'>' if self.exclusive_minimum else '>='} {low:g}"
        if high is not None:
            return f"<= {high:g}"
        return ""

    def as_dict(self) -> dict:
        """Plain data (for JSON): name, type, default, unit, range, description, read_only."""
        return {"name": self.name, "type": self.type.__name__, "default": self.default, "unit": self.unit,
                "range": self.rule(), "minimum": self.minimum, "maximum": self.maximum,
                "description": self.description, "read_only": self.read_only}


class Settings:
    """Mixin for a frozen dataclass of settings: validation, names, dict, replace and specs.

    Subclasses set ``error`` to their own ValueError subclass and may extend ``__post_init__`` (calling
    ``super().__post_init__()`` first) for rules that tie several fields together.
    """

    error: type[ValueError] = SettingError

    def __post_init__(self):
        for spec in self.specs():
            object.__setattr__(self, spec.name, spec.check(getattr(self, spec.name), self.error))

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    @classmethod
    def specs(cls) -> tuple[SettingSpec, ...]:
        return _specs(cls)

    @classmethod
    def spec(cls, name: str) -> SettingSpec:
        return next(s for s in cls.specs() if s.name == name)

    @classmethod
    def pick(cls, values: dict):
        """An instance from the entries of `values` that name its fields (the others are ignored)."""
        names = set(cls.names())
        return cls(**{k: v for k, v in values.items() if k in names})

    def as_dict(self) -> dict:
        return asdict(self)

    def replace(self, **changes):
        """A copy with `changes` applied, validated like a new instance."""
        return type(self)(**{**self.as_dict(), **changes})


@functools.cache
def _specs(cls: type) -> tuple[SettingSpec, ...]:
    # Once per class: every instance validates by them, and a batch of designs makes thousands of instances.
    return tuple(SettingSpec.of(f) for f in fields(cls))


def with_defaults(cls: type, name: str, doc: str, **defaults) -> type:
    """A subclass of the settings dataclass `cls` whose named fields have other defaults (a preset).

    The fields keep their metadata and their place; assign the result to a module-level `name` (pickling)."""
    known = {f.name: f for f in fields(cls)}
    unknown = set(defaults) - set(known)
    if unknown:
        raise TypeError(f"{cls.__name__} has no field {', '.join(sorted(unknown))}")
    changed = [(n, known[n].type, field(default=v, metadata=known[n].metadata)) for n, v in defaults.items()]
    return make_dataclass(name, changed, bases=(cls,), frozen=True,
                          namespace={"__doc__": doc, "__module__": cls.__module__})
