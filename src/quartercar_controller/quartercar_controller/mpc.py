"""Constrained linear MPC with road preview for the quarter car (no ROS imports).

The prediction model is the LQR's (lqr.py: the plant's exact discretization at the control period, in z = [x1 - x2,
x1', x2 - x3, x2']) with the road as a known input (lq_preview.py): the previewed heights over the horizon, the road
held at its last previewed height after them (at x3 itself without preview). The cost is the LQR's, over an
infinite horizon.

The decision variables are corrections to the LQ-preview policy (a pre-stabilized, "closed-loop paradigm" MPC):
F[j] = -K z[j] + feedforward[j] + delta[j], delta held over `moves` blocks of the horizon and 0 after it. The
LQ-preview policy is optimal for this cost, so the cost of any correction is exactly the optimum plus
sum_j W delta[j]^2, W = R + gamma'P gamma: the condensed QP's Hessian is diagonal, and with nothing active its
solution is delta = 0, the LQR (no preview) or the LQ preview, exactly. Constraints over the horizon:

- hard: |F| <= output_limit at each block's start, and |F[0] - F[-1]| <= rate_limit T at the step applied;
- soft (one slack each, penalized quadratically), at `CONSTRAINT_POINTS` points, the limits its model has (the
  nonlinear corner's settings, shared with the plant's by name): -bump_stop_clearance <= x1 - x2 <=
  rebound_stop_clearance (the stops; inf, the default, none), and with tire_lift_off the dynamic tire load
  -kt (x2 - x3) - ct (x2' - x3') >= -(Mb + Mu) g (the tire keeps contact).

Every prediction is one matrix product with the state and the previewed road (built at the design); the QP is
solved by DAQP (a dual active-set solver), its workspace set up once and warm-started from the previous active set.
When the unconstrained answer violates nothing, it is the answer and no QP is solved.
"""
from __future__ import annotations

from dataclasses import dataclass

import daqp
import numpy as np

from quartercar_common.settings import POSITIVE, Settings, setting, with_defaults
from quartercar_controller.interface import State
from quartercar_controller.lq_preview import LqPreviewParameters, feedforward_gains, preview_heights, road_gain
from quartercar_controller.lqr import LqrController, LqrSettings, Redesigned, design_state
from quartercar_controller.pid import GainError
from quartercar_plant.model import QuarterCarParameters
from road_profile.preview import preview_steps

CONSTRAINT_POINTS = 20  # instants over the horizon at which travel and tire load are constrained
INFINITE = 1e30         # DAQP's bound for "none"
# The QP in kN and mm: in N and m its Hessian spans 13 decades, and DAQP cycles to its iteration limit.
KILO, MILLI = 1e3, 1e-3


@dataclass(frozen=True)
class MpcSettings(Settings):
    error = GainError
    horizon: float = setting(0.1, "s", "prediction horizon of the constraints", **POSITIVE, maximum=2.0)
    moves: int = setting(6, "", "blocks of force correction over the horizon (the QP's free variables)",
                         minimum=1, maximum=50)
    rate_limit: float = setting(1.0e6, "N/s", "hard limit on |dF/dt| of the applied force", **POSITIVE,
                                finite=False)
    travel_slack_weight: float = setting(1.0e8, "1/m^2", "cost of travel beyond a stop's clearance", **POSITIVE)
    tire_load_slack_weight: float = setting(3.0e-5, "1/N^2", "cost of a tire load below lift-off ((180 N)^-2)",
                                            **POSITIVE)


@dataclass(frozen=True)
class MpcWeights(MpcSettings, LqPreviewParameters):
    error = GainError


# The tire's weight at its lift-off scale: 1/(20 mm)^2, about the static deflection (Mb + Mu) g / kt = 19 mm.
# The LQR keeps contact only through its cost (10 mm); the MPC has tire contact as a constraint.
MpcParameters = with_defaults(MpcWeights, "MpcParameters", "The MPC's horizon and constraints, the LQR's weights "
                              "and design model, and its preview.", tire_deflection_weight=2500.0)


def block_starts(horizon_steps: int, moves: int) -> np.ndarray:
    """The first step of each correction block: 0, then spaced quadratically (short blocks first)."""
    moves = max(1, min(moves, horizon_steps))
    starts = np.round(horizon_steps * (np.arange(moves) / moves) ** 2).astype(int)
    for i in range(1, moves):  # keep every block at least one step long
        starts[i] = max(starts[i], starts[i - 1] + 1)
    return starts


@dataclass(frozen=True)
class Prediction:
    """The constrained outputs over the horizon, y = y_q q + y_delta delta, q = [z0, x3[0] .. x3[n]]."""

    force_q: np.ndarray     # (moves, len q): F at each block's start
    force_d: np.ndarray     # (moves, moves)
    travel_q: np.ndarray    # (points, len q)
    travel_d: np.ndarray
    tire_q: np.ndarray      # dynamic tire load, N
    tire_d: np.ndarray
    block_lengths: np.ndarray


def predict(core: LqrController, road: np.ndarray, gains: np.ndarray, horizon_steps: int, moves: int,
            params: QuarterCarParameters) -> Prediction:
    """The affine maps from the state, the previewed road and the corrections to the constrained outputs."""
    design, n = core.design, gains.size - 1
    phi, gamma, k = design.phi, design.gamma[:, 0], design.gain
    starts = block_starts(horizon_steps, moves)
    m, width = starts.size, 4 + n + 1
    block_of = np.searchsorted(starts, np.arange(horizon_steps), side="right") - 1
    points = set(np.unique(np.linspace(1, horizon_steps, min(CONSTRAINT_POINTS, horizon_steps)).round().astype(int)))
    z_q, z_d = np.hstack([np.eye(4), np.zeros((4, n + 1))]), np.zeros((4, m))
    rows = {"force": [], "travel": [], "tire": []}
    for j in range(horizon_steps):
        feed = np.zeros(width)
        np.add.at(feed, 4 + np.minimum(j + np.arange(n + 1), n), gains)
        u_q, u_d = feed - k @ z_q, -k @ z_d
        u_d[block_of[j]] += 1.0
        if j in starts:
            rows["force"].append((u_q, u_d))
        step = np.zeros(width)  # x3[j+1] - x3[j], the road held after the preview
        step[4 + min(j + 1, n)] += 1.0
        step[4 + min(j, n)] -= 1.0
        z_q = phi @ z_q + np.outer(gamma, u_q) + np.outer(road, step)
        z_d = phi @ z_d + np.outer(gamma, u_d)
        if j + 1 in points:
            rows["travel"].append((z_q[0], z_d[0]))
            dt, kt, ct = core.time_step, params.tire_stiffness, params.tire_damping
            rows["tire"].append((-kt * z_q[2] - ct * z_q[3] + ct * step / dt, -kt * z_d[2] - ct * z_d[3]))
    stack = {name: (np.array([r[0] for r in v]), np.array([r[1] for r in v])) for name, v in rows.items()}
    return Prediction(*stack["force"], *stack["travel"], *stack["tire"],
                      np.diff(np.append(starts, horizon_steps)))


class MpcController:
    """The MPC at one control period: command(z, road ahead, previous force) -> F."""

    def __init__(self, parameters: MpcParameters, time_step: float):
        values = parameters.as_dict()
        self.parameters = parameters
        self.plant = QuarterCarParameters.pick(values)
        self.core = LqrController(self.plant, time_step, LqrSettings.pick(values))
        self.time_step = self.core.time_step
        self.steps = preview_steps(parameters.preview_time, self.time_step)
        self.gains = feedforward_gains(self.core.design, road_gain(self.plant, self.time_step), self.steps)
        horizon_steps = max(1, preview_steps(parameters.horizon, self.time_step))
        self.prediction = p = predict(self.core, road_gain(self.plant, self.time_step), self.gains, horizon_steps,
                                      parameters.moves, self.plant)
        design = self.core.design
        weight = float(design.r[0, 0] + design.gamma[:, 0] @ design.riccati @ design.gamma[:, 0])
        self.nominal = np.vstack([p.force_q, p.travel_q, p.tire_q])
        moves, points = p.force_d.shape[0], p.travel_d.shape[0]
        self.moves, self.points = moves, points
        slack_travel = np.zeros((points, 2))
        slack_travel[:, 0] = 1.0
        slack_tire = np.zeros((points, 2))
        slack_tire[:, 1] = 1.0
        self.matrix = np.vstack([np.hstack([p.force_d, np.zeros((moves, 2))]),
                                 np.hstack([p.travel_d, -slack_travel]),   # travel - slack <= limit
                                 np.hstack([p.travel_d, slack_travel]),    # travel + slack >= -limit
                                 np.hstack([p.tire_d, slack_tire])])       # load + slack >= -static load
        hessian = np.diag(np.concatenate([2.0 * weight * p.block_lengths,
                                          [2.0 * parameters.travel_slack_weight,
                                           2.0 * parameters.tire_load_slack_weight]]))
        self.bounds = (np.concatenate([np.full(moves, -INFINITE), [0.0, 0.0]]),
                       np.full(moves + 2, INFINITE))
        # Variables in kN (corrections, tire slack) and mm (travel slack); rows in kN and mm.
        self.unit = np.concatenate([np.full(moves, KILO), [MILLI, KILO]])
        rows = np.concatenate([np.full(moves, 1 / KILO), np.full(2 * points, 1 / MILLI), np.full(points, 1 / KILO)])
        self.bound_scale = np.concatenate([1 / self.unit, rows])
        self.matrix = rows[:, None] * self.matrix * self.unit[None, :]
        hessian = self.unit[:, None] * hessian * self.unit[None, :]
        self.limit = self.core.settings.output_limit
        plant = self.plant
        # The limits of the model: none where it has no stop, no tire floor where its tire never lifts off.
        self.travel_low = max(-plant.bump_stop_clearance, -INFINITE)
        self.travel_high = min(plant.rebound_stop_clearance, INFINITE)
        self.tire_floor = -plant.static_tire_load_n if plant.tire_lift_off else -INFINITE
        self.step_change = parameters.rate_limit * self.time_step
        self.solver = daqp.Model()
        lower, upper = self._rows(np.zeros(self.nominal.shape[0]), 0.0)
        self.solver.setup(hessian, np.zeros(moves + 2), self.matrix, upper, lower)
        self.solves = self.failures = 0

    def _rows(self, y: np.ndarray, previous: float) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) of the QP's bounds then rows, for the nominal outputs y."""
        moves, points = self.moves, self.points
        force, travel, tire = y[:moves], y[moves:moves + points], y[moves + points:]
        low_f, high_f = -self.limit - force, self.limit - force
        low_f[0] = max(low_f[0], previous - self.step_change - force[0])
        high_f[0] = min(high_f[0], previous + self.step_change - force[0])
        lower = np.concatenate([self.bounds[0], low_f, np.full(points, -INFINITE), self.travel_low - travel,
                                self.tire_floor - tire])
        upper = np.concatenate([self.bounds[1], high_f, self.travel_high - travel, np.full(points, INFINITE),
                                np.full(points, INFINITE)])
        return (np.clip(lower * self.bound_scale, -INFINITE, INFINITE),
                np.clip(upper * self.bound_scale, -INFINITE, INFINITE))

    def command(self, z: np.ndarray, road: np.ndarray, previous: float) -> float:
        """F for the design state z (4,), the road heights x3[k] .. x3[k+n] and the force applied before."""
        y = self.nominal @ np.concatenate([z, road])
        force = float(y[0])
        moves, points = self.moves, self.points
        travel, tire = y[moves:moves + points], y[moves + points:]
        if (abs(force - previous) <= self.step_change and np.all(np.abs(y[:moves]) <= self.limit)
                and np.all(travel <= self.travel_high) and np.all(travel >= self.travel_low)
                and np.all(tire >= self.tire_floor)):
            return force
        lower, upper = self._rows(y, previous)
        self.solver.update(bupper=upper, blower=lower)
        x, _, exitflag, _ = self.solver.solve()
        self.solves += 1
        if exitflag < 1:
            self.failures += 1  # cannot happen with the slacks; the clipped unconstrained answer if it does
            x = np.zeros(moves + 2)
        low = max(-self.limit, previous - self.step_change)
        high = min(self.limit, previous + self.step_change)
        return min(max(force + float(x[0]) * KILO, low), high)


class Mpc(Redesigned):
    """Constrained MPC on the plant model: force and rate limits, soft travel and tire-contact limits, road preview."""

    Parameters = MpcParameters
    needs_road = True

    @staticmethod
    def label(parameters: MpcParameters) -> str:
        return f"MPC preview {parameters.preview_time:g} s" if parameters.preview_time else "MPC"

    def __init__(self, parameters: MpcParameters | None = None, time_step: float = 1e-3):
        self.parameters = parameters or MpcParameters()
        self.previous = 0.0
        self.design(time_step)

    @property
    def preview_time(self) -> float:
        return self.parameters.preview_time

    def design(self, time_step: float) -> None:
        self.core = MpcController(self.parameters, time_step)

    def command(self, state: State) -> float:
        self.previous = self.core.command(design_state(state), preview_heights(state, self.core.steps), self.previous)
        return self.previous

    def standby(self, state: State, applied_force: float) -> float:
        self.previous = float(applied_force)  # the rate limit counts from the force the plant applies
        return self.core.command(design_state(state), preview_heights(state, self.core.steps), self.previous)
