"""What follows from the built-in controllers' one declaration, their entry points in this package's setup.py
(group ``quartercar.controllers``): the ``NAME_controller`` executables and each controller's label. No ROS imports.

setup.py makes one console script ``NAME_controller`` per entry point, all of them the node's ``main``; ``main``
reads the controller from the name it was started by (``controller_of_executable``). A label is the controller's
``label(parameters)`` at its Parameters' defaults, so a plot names the gains a controller really has.
"""
from __future__ import annotations

import os
from importlib.metadata import distribution

from quartercar_controller import interface

DISTRIBUTION = "quartercar_controller"
EXECUTABLE_SUFFIX = "_controller"


def names() -> tuple[str, ...]:
    """The controllers this package registers, by name."""
    points = distribution(DISTRIBUTION).entry_points.select(group=interface.GROUP)
    return tuple(sorted(point.name for point in points))


def executable(name: str) -> str:
    """The executable that runs the controller `name`: `pid_controller` for `pid`."""
    return f"{name}{EXECUTABLE_SUFFIX}"


def controller_of_executable(path: str) -> str | None:
    """The controller an executable preselects: `pid` for .../pid_controller; None for any other name
    (controller_node, python -m ...), which leaves the choice to `-p controller:=NAME`."""
    base = os.path.basename(path)
    if base.endswith(EXECUTABLE_SUFFIX) and base != EXECUTABLE_SUFFIX:
        return base.removesuffix(EXECUTABLE_SUFFIX)
    return None


def label_of(cls: type) -> str | None:
    """The controller class's `label(parameters)` at its Parameters' defaults; None if it has no label."""
    make = getattr(cls, "label", None)
    return str(make(interface.make_parameters(cls, {}))) if callable(make) else None


def label(name: str) -> str:
    """The registered controller's label (its gains at their defaults), else its name."""
    return label_of(interface.controller_class(name)) or name
