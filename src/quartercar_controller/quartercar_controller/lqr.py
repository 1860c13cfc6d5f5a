"""Full-state LQR for the quarter car, designed on the plant model (no ROS imports).

Design state z = [x1 - x2, x1', x2 - x3, x2'] (suspension travel, body velocity, tire
deflection, wheel velocity): the road only enters through x3', so z = 0 is the
equilibrium over any constant road height. The discrete model is the plant's own
exact ZOH discretization (quartercar_plant.model.discretize) at the control period,
moved into z; the cost per step is

    J = sum_k  w_a a1_k^2 + w_s (x1 - x2)_k^2 + w_t (x2 - x3)_k^2 + w_v1 x1'_k^2 + w_v2 x2'_k^2 + w_F F_k^2

with the body acceleration a1 = (-ks (x1 - x2) - cs (x1' - x2') + F) / Mb depending on F,
hence a state-input cross term N. scipy.linalg.solve_discrete_are gives P and
F_k = -K z_k with K = (R + G'PG)^-1 (G'P Phi + N').
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from quartercar_common.settings import POSITIVE, Settings, setting
from quartercar_controller.interface import State
from quartercar_controller.pid import CONTROL_TIME_STEP, GainError
from quartercar_plant.model import QuarterCarParameters, discretize, physical_state_space

# x = [x1, v1, x2, v2] (with x3 = 0) -> z = [x1 - x2, v1, x2, v2]; x3 enters z3 = x2 - x3 at run time.
TO_DESIGN_STATE = np.array([[1.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


WEIGHT = {"minimum": 0.0}


@dataclass(frozen=True)
class LqrSettings(Settings):
    """Cost weights, each the inverse square of a tolerated size (Bryson's rule)."""

    error = GainError
    body_acceleration_weight: float = setting(1.0, "1/(m/s^2)^2", "1 m/s^2 of body acceleration", **WEIGHT)
    suspension_travel_weight: float = setting(400.0, "1/m^2", "50 mm of suspension travel", **WEIGHT)
    tire_deflection_weight: float = setting(1.0e4, "1/m^2", "dynamic tire deflection x2 - x3 (1e4: 10 mm)", **WEIGHT)
    body_velocity_weight: float = setting(0.0, "1/(m/s)^2", "body velocity", **WEIGHT)
    wheel_velocity_weight: float = setting(0.0, "1/(m/s)^2", "wheel velocity", **WEIGHT)
    force_weight: float = setting(1.0e-6, "1/N^2", "1000 N of actuator force", **WEIGHT)
    output_limit: float = setting(10000.0, "N", "symmetric actuator limit", **POSITIVE)

    def __post_init__(self):
        super().__post_init__()
        if self.force_weight == 0 and self.body_acceleration_weight == 0:
            raise GainError("force_weight or body_acceleration_weight must be > 0 (the force needs a cost)")


@dataclass(frozen=True)
class LqrParameters(LqrSettings, QuarterCarParameters):
    """The node's parameters: the weights and the plant model the gain is designed on."""

    error = GainError


@dataclass(frozen=True)
class LqrDesign:
    phi: np.ndarray     # z[k+1] = phi z[k] + gamma F[k] (constant road)
    gamma: np.ndarray   # (4, 1)
    q: np.ndarray       # (4, 4)
    r: np.ndarray       # (1, 1)
    n: np.ndarray       # (4, 1), cross term
    gain: np.ndarray    # K, (4,): F = -K z
    riccati: np.ndarray  # P

    @property
    def closed_loop_poles(self) -> np.ndarray:
        return np.linalg.eigvals(self.phi - self.gamma @ self.gain[None, :])


def design_model(params: QuarterCarParameters, time_step: float) -> tuple[np.ndarray, np.ndarray]:
    """(phi, gamma) in z from the plant's exact discretization (internal state [x1, v1, x2, Mu v2] at x3 = 0)."""
    m = discretize(params, time_step)
    scale = np.diag([1.0, 1.0, 1.0, params.unsprung_mass])          # x -> plant's internal state
    phi_x = np.linalg.solve(scale, m.phi @ scale)
    gamma_x = np.linalg.solve(scale, m.gamma_force)
    t = TO_DESIGN_STATE
    return t @ phi_x @ np.linalg.inv(t), (t @ gamma_x)[:, None]


def body_acceleration_output(params: QuarterCarParameters) -> tuple[np.ndarray, float]:
    """(C, D) with a1 = C z + D F, read off the plant's physical state space."""
    c, d = body_acceleration_outputs([params])
    return c[0], float(d[0])


def body_acceleration_outputs(params: Sequence[QuarterCarParameters]) -> tuple[np.ndarray, np.ndarray]:
    """body_acceleration_output of each model: C (n, 4) and D (n,)."""
    rows = [physical_state_space(p) for p in params]
    return np.array([a[1] for a, _, _, _ in rows]) @ _FROM_DESIGN_STATE, np.array([b[1, 0] for _, b, _, _ in rows])


_FROM_DESIGN_STATE = np.linalg.inv(TO_DESIGN_STATE)


def cost_matrices(params: QuarterCarParameters, s: LqrSettings):
    q, r, n = cost_matrices_of([params], [s])
    return q[0], r[0], n[0]


def cost_matrices_of(params: Sequence[QuarterCarParameters], settings: Sequence[LqrSettings]):
    """cost_matrices of each (model, weights): Q (n, 4, 4), R (n, 1, 1), N (n, 4, 1)."""
    c, d = body_acceleration_outputs(params)
    w = np.array([[s.body_acceleration_weight, s.suspension_travel_weight, s.body_velocity_weight,
                   s.tire_deflection_weight, s.wheel_velocity_weight, s.force_weight] for s in settings])
    w_a = w[:, 0]
    q = w_a[:, None, None] * (c[:, :, None] * c[:, None, :]) + w[:, None, 1:5] * np.eye(4)
    r = (w_a * d * d + w[:, 5])[:, None, None]
    n = ((w_a * d)[:, None] * c)[:, :, None]
    return q, r, n


def design(params: QuarterCarParameters, time_step: float, settings: LqrSettings | None = None) -> LqrDesign:
    settings = settings or LqrSettings()
    phi, gamma = design_model(params, time_step)
    q, r, n = cost_matrices(params, settings)
    p = scipy.linalg.solve_discrete_are(phi, gamma, q, r, s=n)
    gain = np.linalg.solve(r + gamma.T @ p @ gamma, gamma.T @ p @ phi + n.T)[0]
    return LqrDesign(phi, gamma, q, r, n, gain, p)


def stage_cost(params: QuarterCarParameters, settings: LqrSettings, z: np.ndarray, force: np.ndarray) -> np.ndarray:
    """The design's cost per step for states z (k, 4) and forces (k,), to compare controllers on a run."""
    z, force = np.atleast_2d(z), np.asarray(force, dtype=float)
    return stage_costs([params], [settings], np.ascontiguousarray(z.T)[None], force[None])[0]


def stage_costs(params: Sequence[QuarterCarParameters], settings: Sequence[LqrSettings], z: np.ndarray,
                force: np.ndarray) -> np.ndarray:
    """stage_cost of several runs at once, run i with params[i] and settings[i]: z (runs, 4, k), each state's
    samples a row, and force (runs, k)."""
    q, r, n = cost_matrices_of(params, settings)
    products = np.concatenate([q, n.transpose(0, 2, 1)], axis=1) @ z  # Q z and N' z of each sample, one product
    return np.einsum("nik,nik->nk", products[:, :4], z) + force * (2.0 * products[:, 4] + r[:, 0] * force)


class LqrController:
    """F = -K z, clamped to output_limit. Stateless: a switch into it needs no tracking."""

    needs_road = True  # the tire deflection x2 - x3 needs the road height under the tire

    def __init__(self, params: QuarterCarParameters | None = None, time_step: float = 1e-3,
                 settings: LqrSettings | None = None):
        self.params = params or QuarterCarParameters()
        self.time_step = CONTROL_TIME_STEP.check(time_step, GainError)
        self.settings = settings or LqrSettings()
        self.design = design(self.params, self.time_step, self.settings)

    @property
    def gain(self) -> np.ndarray:
        return self.design.gain

    def update(self, suspension_travel: float, body_velocity: float, tire_deflection: float,
               wheel_velocity: float) -> float:
        """Force in N from x1 - x2 (m), x1' (m/s), x2 - x3 (m), x2' (m/s)."""
        k = self.design.gain
        force = -(k[0] * suspension_travel + k[1] * body_velocity + k[2] * tire_deflection + k[3] * wheel_velocity)
        limit = self.settings.output_limit
        return min(max(float(force), -limit), limit)

    def command(self, state: State) -> float:
        return self.update(state.suspension_travel, state.v1, state.tire_deflection, state.v2)


def design_state(state: State) -> np.ndarray:
    """z = [x1 - x2, x1', x2 - x3, x2'] of a State."""
    return np.array([state.suspension_travel, state.v1, state.tire_deflection, state.v2])


class Redesigned:
    """A controller designed from its `parameters` at its control period by `design(time_step)` (its `core` keeps
    the time step): again at set_control_period, and on a live change, the old design kept if the new is refused."""

    def set_control_period(self, seconds: float) -> None:
        self.design(seconds)

    def set_parameters(self, parameters) -> None:
        previous, self.parameters = self.parameters, parameters
        try:
            self.design(self.core.time_step)
        except ValueError:
            self.parameters = previous
            raise


class Lqr(Redesigned):
    """F = -K z with K designed at start-up, and again on a change of weights or model, at the control period."""

    Parameters = LqrParameters
    needs_road = True  # the tire deflection x2 - x3 needs the road height under the tire

    @staticmethod
    def label(_parameters: LqrParameters) -> str:
        return "LQR"  # its gain follows from ten weights and the model: no short form names it

    def __init__(self, parameters: LqrParameters | None = None, time_step: float = 1e-3):
        self.parameters = parameters or LqrParameters()
        self.design(time_step)

    def design(self, time_step: float) -> None:
        values = self.parameters.as_dict()
        self.core = LqrController(QuarterCarParameters.pick(values), time_step, LqrSettings.pick(values))

    def command(self, state: State) -> float:
        return self.core.command(state)
