"""LQ preview control: the LQR plus the optimal feedforward of the road ahead (no ROS imports).

The LQR's design model (lqr.py, the plant's exact discretization at the control period, in z = [x1 - x2, x1',
x2 - x3, x2']) with the road as its input:

    z[k+1] = phi z[k] + gamma F[k] + road_gain (x3[k+1] - x3[k])

(the plant's first-order hold on x3; a constant road is an equilibrium, so only its increments enter). For a
road known for n steps ahead, and held at its last known height after them, the cost of lqr.py is minimal for

    F[k] = -K z[k] + sum_i feedforward[i] x3[k+i],  i = 0 .. n

with the LQR's K and P: the value function is z'P z + 2 z's[k] + c, s[k] = Acl'(P d[k] + s[k+1]), d[k] the
road's term above, Acl = phi - gamma K, so F[k] = -K z[k] - (R + gamma'P gamma)^-1 gamma'(P d[k] + s[k+1]).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quartercar_controller.interface import State
from quartercar_controller.lqr import (
    TO_DESIGN_STATE,
    LqrController,
    LqrDesign,
    LqrParameters,
    LqrSettings,
    Redesigned,
    design_state,
)
from quartercar_controller.pid import GainError
from quartercar_plant.model import QuarterCarParameters, discretize
from road_profile.preview import PreviewTime, preview_steps


def road_gain(params: QuarterCarParameters, time_step: float) -> np.ndarray:
    """The z-model's road column (4,), from the plant's exact discretization: z[k+1] gets road_gain times
    x3[k+1] - x3[k] (the x3[k] column is its negative: a constant road is an equilibrium)."""
    m = discretize(params, time_step)
    to_internal = np.diag([1.0, 1.0, 1.0, params.unsprung_mass])   # x -> the plant's [x1, v1, x2, Mu v2] ...
    road_in_internal = np.array([0.0, 0.0, 0.0, -params.tire_damping])  # ... - ct x3
    under_tire = np.array([0.0, 0.0, 1.0, 0.0])                     # z3 = x2 - x3
    t, back = TO_DESIGN_STATE, np.linalg.inv(to_internal)
    return t @ back @ (m.gamma_road1 - road_in_internal) - under_tire


def feedforward_gains(design: LqrDesign, road: np.ndarray, steps: int) -> np.ndarray:
    """(steps + 1,) gains on the road heights x3[k] .. x3[k+steps] (N/m), the sum of which is 0."""
    closed = design.phi - design.gamma @ design.gain[None, :]
    weight = float(design.r[0, 0] + design.gamma[:, 0] @ design.riccati @ design.gamma[:, 0])
    gains = np.zeros(steps + 1)
    row = design.gamma[:, 0] / weight  # W^-1 gamma' (Acl')^j, as a row
    for j in range(steps):
        h = float(row @ design.riccati @ road)  # F[k] -= h (x3[k+j+1] - x3[k+j])
        gains[j] += h
        gains[j + 1] -= h
        row = row @ closed.T
    return gains


def preview_heights(state: State, steps: int) -> np.ndarray:
    """The previewed heights x3[k] .. x3[k+steps] the state carries: a shorter preview is held at its last height,
    a longer one cut; none at all is the road held at x3 (no preview)."""
    given = np.asarray(state.preview[:steps + 1], dtype=float) if state.preview else np.array([state.x3])
    if given.size < steps + 1:
        given = np.concatenate([given, np.full(steps + 1 - given.size, given[-1])])
    return given


@dataclass(frozen=True)
class LqPreviewParameters(PreviewTime, LqrParameters):
    """The LQR's weights and design model, and how far ahead it sees the road."""

    error = GainError


class LqPreview(Redesigned):
    """F = -K z + feedforward of the previewed road: the unconstrained optimum of the LQR's cost, clamped."""

    Parameters = LqPreviewParameters
    needs_road = True

    @staticmethod
    def label(parameters: LqPreviewParameters) -> str:
        return f"LQ preview {parameters.preview_time:g} s"

    def __init__(self, parameters: LqPreviewParameters | None = None, time_step: float = 1e-3):
        self.parameters = parameters or LqPreviewParameters()
        self.design(time_step)

    @property
    def preview_time(self) -> float:
        return self.parameters.preview_time

    def design(self, time_step: float) -> None:
        values = self.parameters.as_dict()
        plant = QuarterCarParameters.pick(values)
        self.core = LqrController(plant, time_step, LqrSettings.pick(values))
        self.steps = preview_steps(self.parameters.preview_time, self.core.time_step)
        self.gains = feedforward_gains(self.core.design, road_gain(plant, self.core.time_step), self.steps)

    def command(self, state: State) -> float:
        force = float(self.gains @ preview_heights(state, self.steps) - self.core.gain @ design_state(state))
        limit = self.core.settings.output_limit
        return min(max(force, -limit), limit)
