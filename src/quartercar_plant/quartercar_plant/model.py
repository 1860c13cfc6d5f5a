"""2-DOF quarter-car model and its exact discretization (no ROS imports).

Coordinates are measured from static equilibrium, so gravity does not appear:

    Mb x1'' = -ks (x1 - x2) - cs (x1' - x2') + F
    Mu x2'' = +ks (x1 - x2) + cs (x1' - x2') - kt (x2 - x3) - ct (x2' - x3') - F

F acts between the masses (action = reaction). The report's eqs. 8-11 apply F
with the same sign to both masses; we deliberately do not.

The road velocity x3' enters through ct. To integrate exactly with a road that
is linear between samples (first-order hold) we change the wheel velocity state
to p = Mu x2' - ct x3, which absorbs ct x3' so that the only road input is x3.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from quartercar_common.settings import POSITIVE, SettingError, Settings, SettingSpec, setting

STANDARD_GRAVITY = 9.80665  # m/s^2
# A stop's clearance: >= 0 m, inf (the default) for no stop; ROS parameters and params files carry .inf.
CLEARANCE = {"minimum": 0.0, "finite": False}


class ParameterError(SettingError):
    """A model parameter is invalid; the message names it and says why."""




def require_positive_finite(name: str, value) -> float:
    """Return value as float or raise ParameterError naming the parameter."""
    return SettingSpec(name, float, 1.0, **POSITIVE).check(value, ParameterError)


@dataclass(frozen=True)
class QuarterCarParameters(Settings):
    """Physical parameters in SI units. Defaults are the report's Table 1."""

    error = ParameterError
    sprung_mass: float = setting(300.0, "kg", "Mb, the body's share on this corner", **POSITIVE)
    unsprung_mass: float = setting(50.0, "kg", "Mu, wheel, hub and brake", **POSITIVE)
    suspension_stiffness: float = setting(18000.0, "N/m", "ks, spring between body and wheel", **POSITIVE)
    suspension_damping: float = setting(1200.0, "N s/m", "cs, damper between body and wheel", **POSITIVE)
    tire_stiffness: float = setting(180000.0, "N/m", "kt, tire between wheel and road", **POSITIVE)
    tire_damping: float = setting(800.0, "N s/m", "ct, tire damping", **POSITIVE)
    # The nonlinear corner (corner.py), every feature off by default: the linear model above, bit for bit.
    tire_lift_off: bool = setting(False, "", "the tire only pushes: the wheel leaves the road where its total force "
                                  "(Mb + Mu) g + kt (x3 - x2) + ct (x3' - x2') would pull")
    bump_stop_clearance: float = setting(math.inf, "m", "compression x2 - x1 from static at which the bump stop "
                                         "engages; inf: no stop", **CLEARANCE)
    bump_stop_stiffness: float = setting(200000.0, "N/m", "the bump stop's force per m of penetration", **POSITIVE)
    rebound_stop_clearance: float = setting(math.inf, "m", "extension x1 - x2 from static at which the rebound "
                                            "stop engages; inf: no stop", **CLEARANCE)
    rebound_stop_stiffness: float = setting(100000.0, "N/m", "the rebound stop's force per m of penetration",
                                            **POSITIVE)
    suspension_damping_rebound: float = setting(0.0, "N s/m", "damping while the suspension extends (x1' - x2' > 0); "
                                                "0: suspension_damping", minimum=0.0)

    @property
    def static_tire_load_n(self) -> float:
        return (self.sprung_mass + self.unsprung_mass) * STANDARD_GRAVITY

    @property
    def rebound_damping(self) -> float:
        """The damping in force while the suspension extends (N s/m)."""
        return self.suspension_damping_rebound or self.suspension_damping

    @property
    def nonlinear(self) -> bool:
        """Whether any feature of the nonlinear corner is on (then corner.py integrates it)."""
        return nonlinear_corner(self.tire_lift_off, self.bump_stop_clearance, self.rebound_stop_clearance,
                                self.suspension_damping, self.rebound_damping)


# The linear model's parameters, the report's Table 1 (transfer functions and loop figures use these alone).
LINEAR_PARAMETERS = ("sprung_mass", "unsprung_mass", "suspension_stiffness", "suspension_damping", "tire_stiffness",
                     "tire_damping")


def nonlinear_corner(tire_lift_off: bool, bump_stop_clearance: float, rebound_stop_clearance: float,
                     suspension_damping: float, rebound_damping: float) -> bool:
    """True if a corner with these settings leaves the linear model: the one rule of every model."""
    return (tire_lift_off or math.isfinite(bump_stop_clearance) or math.isfinite(rebound_stop_clearance)
            or rebound_damping != suspension_damping)


def continuous_state_space(params: QuarterCarParameters) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) for internal state xi = [x1, v1, x2, p] and input u = [F, x3]."""
    mb, mu = params.sprung_mass, params.unsprung_mass
    ks, cs = params.suspension_stiffness, params.suspension_damping
    kt, ct = params.tire_stiffness, params.tire_damping
    # x2' = (p + ct x3) / Mu
    dx2 = np.array([0.0, 0.0, 0.0, 1.0 / mu]), np.array([0.0, ct / mu])
    a = np.zeros((4, 4))
    b = np.zeros((4, 2))
    a[0, 1] = 1.0
    # v1' = (-ks (x1 - x2) - cs (v1 - x2') + F) / Mb
    a[1] = (np.array([-ks, -cs, ks, 0.0]) + cs * dx2[0]) / mb
    b[1] = (np.array([1.0, 0.0]) + cs * dx2[1]) / mb
    a[2], b[2] = dx2
    # p' = ks (x1 - x2) + cs (v1 - x2') - kt (x2 - x3) - ct x2' - F
    a[3] = np.array([ks, cs, -ks - kt, 0.0]) - (cs + ct) * dx2[0]
    b[3] = np.array([-1.0, kt]) - (cs + ct) * dx2[1]
    return a, b


def physical_state_space(params: QuarterCarParameters):
    """(A, B, C, D) in physical coordinates [x1, v1, x2, v2] with input [F, x3, x3'].

    Used for analysis and as an independent reference in tests; the integrator
    uses the absorbed form above because x3' is not available from samples.
    """
    mb, mu = params.sprung_mass, params.unsprung_mass
    ks, cs = params.suspension_stiffness, params.suspension_damping
    kt, ct = params.tire_stiffness, params.tire_damping
    a = np.array([
        [0.0, 1.0, 0.0, 0.0],
        [-ks / mb, -cs / mb, ks / mb, cs / mb],
        [0.0, 0.0, 0.0, 1.0],
        [ks / mu, cs / mu, -(ks + kt) / mu, -(cs + ct) / mu],
    ])
    b = np.array([
        [0.0, 0.0, 0.0],
        [1.0 / mb, 0.0, 0.0],
        [0.0, 0.0, 0.0],
        [-1.0 / mu, kt / mu, ct / mu],
    ])
    return a, b, np.eye(4), np.zeros((4, 3))


@dataclass(frozen=True)
class DiscreteMatrices:
    """xi[k+1] = phi xi[k] + gamma_force F[k] + gamma_road0 x3[k] + gamma_road1 x3[k+1]."""

    phi: np.ndarray
    gamma_force: np.ndarray
    gamma_road0: np.ndarray
    gamma_road1: np.ndarray


def hold_discretization(a: np.ndarray, b: np.ndarray, time_step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(phi, G0, G1) of x' = A x + B u over one step, for inputs held or ramped between samples.

    One matrix exponential of the augmented system [[A, B, 0], [0, 0, I], [0, 0, 0]]
    gives phi, the hold integral G0 and the ramp integral G1; with the input
    u(t) = u_k + (u_{k+1} - u_k) (t - t_k)/dt the update is
    phi x + G0 u_k + G1 (u_{k+1} - u_k)/dt. A zero-order-held input uses only G0.
    Shared by every vehicle model (quarter, half and full car).
    """
    time_step = require_positive_finite("time_step", time_step)
    n, m = b.shape
    aug = np.zeros((n + 2 * m, n + 2 * m))
    aug[:n, :n] = a
    aug[:n, n:n + m] = b
    aug[n:n + m, n + m:] = np.eye(m)
    e = scipy.linalg.expm(aug * time_step)
    return e[:n, :n], e[:n, n:n + m], e[:n, n + m:] / time_step


def discretize(params: QuarterCarParameters, time_step: float) -> DiscreteMatrices:
    """Exact discretization: zero-order hold on F, first-order hold on x3 (see hold_discretization)."""
    time_step = require_positive_finite("time_step", time_step)
    phi, g0, g1 = hold_discretization(*continuous_state_space(params), time_step)
    return DiscreteMatrices(
        phi=phi,
        gamma_force=g0[:, 0].copy(),
        gamma_road0=(g0[:, 1] - g1[:, 1]).copy(),
        gamma_road1=g1[:, 1].copy(),
    )


class QuarterCarView:
    """The quarter car's state as its integrators (here and corner.NonlinearQuarterCar) keep it: _physical
    (x1, v1, x2, v2), _road and _force, floats."""

    @property
    def road_height(self) -> float:
        return self._road

    @property
    def applied_force(self) -> float:
        """The force held over the step that ended at the current time."""
        return self._force

    @property
    def state(self) -> np.ndarray:
        """Physical state [x1, v1, x2, v2] (m, m/s) at the current time."""
        return np.array(self._physical)

    @property
    def physical_state(self) -> tuple[float, float, float, float]:
        """The same as a tuple of floats (x1, v1, x2, v2)."""
        return self._physical


class QuarterCar(QuarterCarView):
    """The discrete plant: holds the state and advances it one time step at a time."""

    def __init__(self, params: QuarterCarParameters | None = None, time_step: float = 1e-3):
        self.params = params or QuarterCarParameters()
        self.time_step = require_positive_finite("time_step", time_step)
        self._load(discretize(self.params, self.time_step))
        self.reset()

    def _load(self, matrices: DiscreteMatrices) -> None:
        self.matrices = matrices
        # One row per internal state of [phi | gamma_force | gamma_road0 | gamma_road1], as floats (see step).
        self._rows = tuple(map(tuple, np.column_stack(
            (matrices.phi, matrices.gamma_force, matrices.gamma_road0, matrices.gamma_road1)).tolist()))

    def reset(self, road_height: float = 0.0) -> None:
        """Static equilibrium over a road at height road_height (all springs at rest)."""
        ct = self.params.tire_damping
        self._xi = (float(road_height), 0.0, float(road_height), -ct * road_height)
        self._road = float(road_height)
        self._force = 0.0
        self._update_physical()

    def set_parameters(self, params: QuarterCarParameters) -> None:
        """New physical parameters from the next step on; the physical state carries over
        (the internal wheel state p = Mu v2 - ct x3 is recomputed with the new Mu and ct)."""
        x1, v1, x2, v2 = self.state
        self.params = params
        self._load(discretize(params, self.time_step))
        self._xi = (x1, v1, x2, params.unsprung_mass * v2 - params.tire_damping * self._road)
        self._update_physical()

    def set_state(self, physical, road: float, force: float) -> None:
        """Take over a physical state [x1, v1, x2, v2], the road under it and the force held (another integrator's)."""
        x1, v1, x2, v2 = (float(v) for v in physical)
        self._road, self._force = float(road), float(force)
        self._xi = (x1, v1, x2, self.params.unsprung_mass * v2 - self.params.tire_damping * self._road)
        self._update_physical()

    def carry_over(self, other) -> None:
        """The state of another quarter-car integrator (a parameter change that switches integrators)."""
        self.set_state(other.physical_state, other.road_height, other.applied_force)

    def step(self, force: float, road_next: float) -> None:
        """Advance from t_k to t_k+1 with force held and the road linear to road_next."""
        # phi xi + gamma_force F + gamma_road0 x3[k] + gamma_road1 x3[k+1] in Python floats: for four states,
        # numpy's per-call overhead would be most of the step (docs/performance.md). It rounds differently from
        # numpy's matrix product, in the last digits only.
        x1, v1, x2, p = self._xi
        force, road, road_next = float(force), self._road, float(road_next)
        self._xi = tuple(r[0] * x1 + r[1] * v1 + r[2] * x2 + r[3] * p + r[4] * force + r[5] * road + r[6] * road_next
                         for r in self._rows)
        self._road = road_next
        self._force = force
        self._update_physical()

    def _update_physical(self) -> None:
        # Once per step, as Python floats: the state is read 3 times a step (messages, IMU, divergence
        # check), and building a numpy array each time cost more than the step's matrix product.
        x1, v1, x2, p = self._xi
        self._physical = (x1, v1, x2, (p + self.params.tire_damping * self._road) / self.params.unsprung_mass)

    def body_acceleration(self, state: np.ndarray | None = None) -> float:
        """x1'' at the end of the last step (the held force still acting), in m/s^2."""
        x1, v1, x2, v2 = self._physical if state is None else state
        p = self.params
        return (-p.suspension_stiffness * (x1 - x2) - p.suspension_damping * (v1 - v2)
                + self._force) / p.sprung_mass
