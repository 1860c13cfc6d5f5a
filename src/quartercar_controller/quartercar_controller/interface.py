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
first command with the period the controller runs at), ``preview_time`` (s, default 0: with > 0 every state
carries the road ahead in ``state.preview``, from /road/preview or the offline engine's road),
``standby(state, applied_force)`` (an answer while another controller drives; default ``command``),
``set_parameters(parameters)`` (a live change; default: a new instance), a static ``label(parameters) -> str``
(what plots call it; default: its name, built_in.py).
No ROS imports.
"""
from __future__ import annotations

import time
from importlib.metadata import EntryPoint
from typing import NamedTuple

from quartercar_common import registry
from road_profile.preview import resample_preview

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
    # m, the road ahead: heights at t, t + T, ... t + preview_time (T the control period), only for a controller
    # with a preview_time > 0; () otherwise
    preview: tuple = ()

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
    """A controller as the node and the offline loop drive it: the optional members with their defaults.
    Each command and standby is timed: last_compute_time_s, the wall time of the controller's own call, also
    appended to compute_times_s if that is a list (the offline engine's)."""

    def __init__(self, cls: type, parameters, control_period: float):
        self.cls = cls
        self.control_period = control_period
        self.needs_road = bool(getattr(cls, "needs_road", False))
        self.controller = self._create(parameters)
        self.last_compute_time_s = 0.0
        self.compute_times_s: list[float] | None = None

    @property
    def preview_time(self) -> float:
        """s, the road ahead the controller wants in state.preview (0.0: none)."""
        return float(getattr(self.controller, "preview_time", 0.0) or 0.0)

    def _create(self, parameters):
        controller = self.cls(parameters)
        set_period = getattr(controller, "set_control_period", None)
        if set_period is not None:
            set_period(self.control_period)
        return controller

    def command(self, state: State) -> float:
        started = time.perf_counter()
        force = float(self.controller.command(state))
        self._timed(started)
        return force

    def standby(self, state: State, applied_force: float) -> float:
        standby = getattr(self.controller, "standby", None)
        if standby is None:
            return self.command(state)
        started = time.perf_counter()
        force = float(standby(state, applied_force))
        self._timed(started)
        return force

    def _timed(self, started: float) -> None:
        self.last_compute_time_s = time.perf_counter() - started
        if self.compute_times_s is not None:
            self.compute_times_s.append(self.last_compute_time_s)

    def preview_of(self, heights, time_step: float) -> tuple:
        """The road ahead as the controller wants it (state.preview) from heights spaced time_step apart
        (/road/preview's): at the control period, over its preview_time, the last height held if it is short."""
        return resample_preview(heights, time_step, self.control_period, self.preview_time)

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
