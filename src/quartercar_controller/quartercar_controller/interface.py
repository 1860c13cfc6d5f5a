"""The one controller interface, and the registry of controllers (entry-point group ``quartercar.controllers``).

A controller is a class with two members, and nothing of ROS::

    @dataclass(frozen=True)
    class ToyParameters:            # its fields become the node's ROS parameters
        gain: float = field(default=1000.0, metadata={"unit": "N/m", "description": "..."})

    class Toy:
        Parameters = ToyParameters
        def __init__(self, parameters): ...
        def command(self, state) -> float: ...      # the force in N for this State

registered in its distribution's entry points::

    [options.entry_points]  /  entry_points={"quartercar.controllers": ["toy = toy_controller:Toy"]}

Optional members, each with a default here: ``needs_road`` (False: ``state.x3`` is 0.0 unless True, which
pairs every state with the road height the plant used), ``set_control_period(seconds)`` (called before the
first command with the period the controller runs at), ``standby(state, applied_force)`` (an answer while
another controller drives; default ``command``), ``set_parameters(parameters)`` (a live change; default: a
new instance), a static ``label(parameters) -> str`` (what plots call it; default: its name, built_in.py).
No ROS imports.
"""
from __future__ import annotations

from importlib.metadata import EntryPoint
from typing import NamedTuple

from quartercar_common import registry

GROUP = "quartercar.controllers"


class State(NamedTuple):
    """What a controller reads at one control instant, in SI units (immutable; made once per control step,
    so a tuple: cheaper to build than a frozen dataclass)."""

    t: float          # s, the state's stamp
    x1: float         # m, body displacement
    x2: float         # m, wheel displacement
    v1: float = 0.0   # m/s, body velocity
    v2: float = 0.0   # m/s, wheel velocity
    x3: float = 0.0   # m, road height under the tire (0.0 unless the controller needs_road)

    @property
    def suspension_travel(self) -> float:
        """x1 - x2, m."""
        return self.x1 - self.x2

    @property
    def relative_velocity(self) -> float:
        """x1' - x2', m/s: positive while the suspension extends."""
        return self.v1 - self.v2

    @property
    def tire_deflection(self) -> float:
        """x2 - x3, m: negative while the tire is compressed beyond its static load."""
        return self.x2 - self.x3


class ControllerNotFound(registry.NotRegistered):
    """No installed distribution registers a controller of that name."""


def registered() -> dict[str, EntryPoint]:
    """Every controller registered in the entry-point group, by name (read once per process)."""
    return registry.registered(GROUP)


def controller_class(name: str) -> type:
    """The class registered as `name`; ControllerNotFound lists the names there are."""
    points = registered()
    cls = registry.load(GROUP, name, ControllerNotFound, "controller")
    if not isinstance(getattr(cls, "Parameters", None), type) or not callable(getattr(cls, "command", None)):
        raise TypeError(f"controller {name!r} ({points[name].value}) needs a Parameters dataclass and command(state)")
    return cls


# A controller's Parameters are read as every registered class's are.
parameter_specs = registry.parameter_specs
make_parameters = registry.make_parameters


class Hosted:
    """A controller as the node and the offline loop drive it: the optional members with their defaults."""

    def __init__(self, cls: type, parameters, control_period: float):
        self.cls = cls
        self.control_period = control_period
        self.needs_road = bool(getattr(cls, "needs_road", False))
        self.controller = self._create(parameters)

    def _create(self, parameters):
        controller = self.cls(parameters)
        set_period = getattr(controller, "set_control_period", None)
        if set_period is not None:
            set_period(self.control_period)
        return controller

    def command(self, state: State) -> float:
        return float(self.controller.command(state))

    def standby(self, state: State, applied_force: float) -> float:
        standby = getattr(self.controller, "standby", None)
        return float(standby(state, applied_force)) if standby is not None else self.command(state)

    def set_parameters(self, parameters) -> None:
        """A live change; raises ValueError (the old controller stays) if the new parameters are refused."""
        setter = getattr(self.controller, "set_parameters", None)
        if setter is not None:
            setter(parameters)
        else:
            self.controller = self._create(parameters)


def host(name: str, values: dict, control_period: float) -> Hosted:
    """The registered controller `name` with the parameters named in `values`, at `control_period` s."""
    cls = controller_class(name)
    return Hosted(cls, make_parameters(cls, values), control_period)


def describe(name: str) -> dict:
    """Plain data for `quartercar controllers --json`: name, class, needs_road and the parameters."""
    point = registered()[name]
    cls = controller_class(name)
    return {"name": name, "class": point.value, "distribution": registry.distribution(point),
            "needs_road": bool(getattr(cls, "needs_road", False)),
            "description": (cls.__doc__ or "").strip().splitlines()[0] if cls.__doc__ else "",
            "parameters": [spec.as_dict() for spec in parameter_specs(cls)]}
