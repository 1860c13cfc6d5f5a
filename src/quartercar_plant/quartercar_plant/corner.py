"""The nonlinear corner: a tire that only pushes, bump and rebound stops, rebound damping, integrated
exactly mode by mode (no ROS imports).

Coordinates are the linear model's (from static equilibrium, model.py and vehicles.py). Corner i has its
body displacement y_i = G_i q, its wheel z_i and its road r_i; d_i = y_i - z_i is the suspension's extension.
The force of the suspension on the body is

    f_i = -ks d_i - c_i d_i' + F_i + kb max(0, -d_i - cb) - kr max(0, d_i - cr)
    c_i = cr_damping while d_i' > 0 (rebound), cs otherwise

and the tire's force on the wheel, beyond its static load W_i, is kt (r_i - z_i) + ct (r_i' - z_i') while its
total W_i + kt (r_i - z_i) + ct (r_i' - z_i') is > 0, else -W_i (airborne: gravity, the suspension's preload).

    M q'' = G^T f,    mu_i z_i'' = -f_i + tire_i

A mode is one side of each of the four guards of every corner (tire total force, bump-stop penetration,
rebound-stop penetration, suspension rate). Within a mode the dynamics are linear with a constant term;
with the force held and the road linear over the step (r' = s constant), the augmented state
[x, F, r, s, 1] (x = [q, q', z, z']) evolves as e^{M t}, exactly. Every force is continuous across its guard.
A step propagates in the start mode; if a guard's sign at the end disagrees with the mode, the earliest
crossing is located by brentq on the guard propagated exactly from the last event, the state is advanced
there, the mode switched and the rest of the step integrated in the new mode (as often as needed).
An excursion that leaves and re-enters a mode within one step (both ends on the same side) is not seen.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.optimize

from quartercar_plant.model import require_positive_finite

GUARDS = ("tire", "bump_stop", "rebound_stop", "rebound_damping")  # per corner; True: contact, engaged, rebound
# A guard's sign at a step's start is trusted over the mode carried from the last step only beyond this: an
# event located at the very end of the last step leaves the guard at rounding distance from 0.
START_TOLERANCE = 1e-9
EVENT_TOLERANCE_S = 1e-12  # brentq's xtol on the event time
MAX_EVENTS_PER_STEP = 64   # beyond it the step ends in the mode reached (counted in unresolved_steps)


def suspension_forces(layout, deflection, deflection_rate, forces):
    """f, the suspension's force on the body over each corner (N), with the stops and the rebound damping of
    a nonlinear layout (one sample (n_c,) or a run (n, n_c))."""
    d, rate = np.asarray(deflection, dtype=float), np.asarray(deflection_rate, dtype=float)
    if not layout.nonlinear:
        return -layout.suspension_stiffness * d - layout.suspension_damping * rate + forces
    damping = np.where(rate > 0, layout.rebound_damping, layout.suspension_damping)
    bump, rebound = stop_forces(layout, d)
    return -layout.suspension_stiffness * d - damping * rate + forces + bump - rebound


def stop_forces(layout, deflection) -> tuple[np.ndarray, np.ndarray]:
    """The bump stop's and the rebound stop's force magnitudes (N) at suspension extension `deflection`."""
    d = np.asarray(deflection, dtype=float)
    return (layout.bump_stop_stiffness * np.maximum(0.0, -d - layout.bump_stop_clearance),
            layout.rebound_stop_stiffness * np.maximum(0.0, d - layout.rebound_stop_clearance))


def tire_forces(layout, road, road_rate, wheel, wheel_rate):
    """The tires' total force (N, static load included; 0 while airborne with tire_lift_off)."""
    total = (layout.static_tire_load + layout.tire_stiffness * (np.asarray(road) - wheel)
             + layout.tire_damping * (np.asarray(road_rate) - wheel_rate))
    return np.where(layout.tire_lift_off, np.maximum(0.0, total), total)


class PiecewiseLinearCorners:
    """The discrete nonlinear plant of a CornerLayout (vehicles.py): holds the physical state
    x = [q, q', z, z'], the road and the mode, and advances them one step at a time, events included.

    last_events: the mode changes of the last step, (time into the step in s, guard index, new side);
    the guard index is kind * n_c + corner, kind as in GUARDS."""

    def __init__(self, layout, time_step: float = 1e-3):
        self.time_step = require_positive_finite("time_step", time_step)
        self.unresolved_steps = 0
        self.last_events: list[tuple[float, int, bool]] = []
        self._set_layout(layout)
        self.reset(np.zeros(len(layout.corners)))

    # the model -----------------------------------------------------------------
    def _set_layout(self, layout) -> None:
        self.layout = layout
        nb, nc = layout.geometry.shape[1], layout.geometry.shape[0]
        self._nb, self._nc, self._n = nb, nc, 2 * nb + 2 * nc
        self._size = self._n + 3 * nc + 1
        self._modes: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
        g, n, one = layout.geometry, self._n, self._size - 1
        iz, iw, ir, i_s = self._columns()
        guards = np.zeros((4 * nc, self._size))
        for i in range(nc):
            guards[i, [ir[i], iz[i], i_s[i], iw[i]]] = (layout.tire_stiffness[i], -layout.tire_stiffness[i],
                                                        layout.tire_damping[i], -layout.tire_damping[i])
            guards[i, one] = layout.static_tire_load[i]
            guards[nc + i, :nb], guards[nc + i, iz[i]] = -g[i], 1.0
            guards[2 * nc + i, :nb], guards[2 * nc + i, iz[i]] = g[i], -1.0
            guards[3 * nc + i, nb:2 * nb], guards[3 * nc + i, iw[i]] = g[i], -1.0
        bump, rebound = layout.bump_stop_clearance, layout.rebound_stop_clearance
        self._enabled = np.concatenate([layout.tire_lift_off, np.isfinite(bump), np.isfinite(rebound),
                                        layout.rebound_damping != layout.suspension_damping])
        guards[nc:2 * nc, one] = -np.where(np.isfinite(bump), bump, 0.0)
        guards[2 * nc:3 * nc, one] = -np.where(np.isfinite(rebound), rebound, 0.0)
        self._guards = guards
        self._guard_state, self._guard_inputs = guards[:, :n], guards[:, n:]

    def _columns(self):
        nb, nc, n = self._nb, self._nc, self._n
        iz = np.arange(2 * nb, 2 * nb + nc)
        return iz, iz + nc, np.arange(n + nc, n + 2 * nc), np.arange(n + 2 * nc, n + 3 * nc)

    def mode_matrix(self, mode: tuple) -> np.ndarray:
        """M of one mode (its sides of every guard, GUARDS order): z' = M z for z = [x, F, r, s, 1]."""
        lay, nb, nc, n, size = self.layout, self._nb, self._nc, self._n, self._size
        contact, bump, rebound, rebound_damping = np.array(mode, dtype=bool).reshape(4, nc)
        g = lay.geometry
        iz, iw, ir, i_s = self._columns()
        one = size - 1
        f = np.zeros((nc, size))
        damping = np.where(rebound_damping, lay.rebound_damping, lay.suspension_damping)
        stop = np.where(bump, lay.bump_stop_stiffness, 0.0) + np.where(rebound, lay.rebound_stop_stiffness, 0.0)
        f[:, :nb] = -(lay.suspension_stiffness + stop)[:, None] * g
        f[:, nb:2 * nb] = -damping[:, None] * g
        f[np.arange(nc), iz] = lay.suspension_stiffness + stop
        f[np.arange(nc), iw] = damping
        f[np.arange(nc), np.arange(n, n + nc)] = 1.0
        f[:, one] = (lay.rebound_stop_stiffness * np.where(rebound, lay.rebound_stop_clearance, 0.0)
                     - lay.bump_stop_stiffness * np.where(bump, lay.bump_stop_clearance, 0.0))
        tire = np.zeros((nc, size))
        for i in range(nc):
            if contact[i]:
                tire[i, [ir[i], iz[i], i_s[i], iw[i]]] = (lay.tire_stiffness[i], -lay.tire_stiffness[i],
                                                          lay.tire_damping[i], -lay.tire_damping[i])
            else:
                tire[i, one] = -lay.static_tire_load[i]
        m = np.zeros((size, size))
        m[:nb, nb:2 * nb] = np.eye(nb)
        m[nb:2 * nb] = (g.T @ f) / lay.body_inertia[:, None]
        m[iz, iw] = 1.0
        m[iw] = (tire - f) / lay.unsprung_mass[:, None]
        m[ir, i_s] = 1.0
        return m

    def _mode(self, mode: tuple) -> tuple[np.ndarray, np.ndarray]:
        """(M, the rows of e^{M dt} that give x) of a mode, computed once."""
        cached = self._modes.get(mode)
        if cached is None:
            m = self.mode_matrix(mode)
            cached = self._modes[mode] = (m, scipy.linalg.expm(m * self.time_step)[:self._n])
        return cached

    def _propagator(self, mode: tuple, seconds: float) -> np.ndarray:
        if seconds == self.time_step:
            return self._mode(mode)[1]
        return scipy.linalg.expm(self._mode(mode)[0] * seconds)[:self._n]

    # state -------------------------------------------------------------------------
    def reset(self, roads) -> None:
        """Static equilibrium over corner road heights `roads` (in contact, no stop engaged)."""
        roads = np.asarray(roads, dtype=float).reshape(self._nc)
        nb, nc = self._nb, self._nc
        if np.all(roads == roads[0]):
            q = np.zeros(nb)
            q[0] = roads[0]
            self._x = np.concatenate([q, np.zeros(nb), roads, np.zeros(nc)])
        else:  # uneven ground: the linear model's rest (x' = 0 in the contact mode)
            m = self.mode_matrix((True,) * nc + (False,) * 3 * nc)[:self._n]
            rest = m[:, self._n + nc:self._n + 2 * nc] @ roads
            self._x = -np.linalg.lstsq(m[:, :self._n], rest, rcond=None)[0]
        self._road = roads.copy()
        self._force = np.zeros(nc)
        self._flags = self._sides(self._augmented(self._x, self._force, roads, np.zeros(nc)), None)
        self.last_events = []

    def set_layout(self, layout) -> None:
        """New parameters from the next step on; the physical state carries over, the mode is re-read."""
        self._set_layout(layout)
        self._flags = self._sides(self._augmented(self._x, self._force, self._road, np.zeros(self._nc)), None)

    def carry_over(self, other) -> None:
        """The state of another integrator of the same car (a parameter change that switches integrators)."""
        self._road, self._force = other.road_heights, other.applied_forces
        self._x = np.concatenate([other.body_position, other.body_velocity, other.wheel_displacement,
                                  other.wheel_velocity])
        self._flags = self._sides(self._augmented(self._x, self._force, self._road, np.zeros(self._nc)), None)

    def guard_values(self, z: np.ndarray) -> np.ndarray:
        """Every guard (GUARDS order, corner by corner within each) at augmented states z (..., size):
        > 0 on the contact, engaged or rebound side. The tire's is its total force."""
        return np.asarray(z) @ self._guards.T

    @property
    def enabled_guards(self) -> np.ndarray:
        """Which guards the layout's settings switch on (the others keep their linear side)."""
        return self._enabled.copy()

    @staticmethod
    def _augmented(x, forces, roads, slopes) -> np.ndarray:
        return np.concatenate([x, forces, roads, slopes, (1.0,)])

    def _sides(self, z: np.ndarray, carried: tuple | None) -> tuple:
        """The mode at z: each enabled guard's side, a carried side kept within START_TOLERANCE of 0."""
        g = self._guards @ z
        side = g > 0
        if carried is not None:
            side = np.where(np.abs(g) <= START_TOLERANCE, carried, side)
        base = np.concatenate([np.ones(self._nc, dtype=bool), np.zeros(3 * self._nc, dtype=bool)])
        return tuple(bool(v) for v in np.where(self._enabled, side, base))

    # a step ------------------------------------------------------------------------
    def step(self, forces, roads_next) -> None:
        """Advance from t_k to t_k+1 with the forces held and each corner's road linear to roads_next."""
        forces = np.array(forces, dtype=float).reshape(self._nc)
        roads_next = np.array(roads_next, dtype=float).reshape(self._nc)
        slopes = (roads_next - self._road) / self.time_step
        z = self._augmented(self._x, forces, self._road, slopes)
        self._x, self._flags = self.advance(z, self._flags, roads_next)
        self._road = roads_next
        self._force = forces

    def advance(self, z: np.ndarray, carried: tuple, roads_next: np.ndarray) -> tuple[np.ndarray, tuple]:
        """x at the step's end and the mode there, from z = [x, F, r, s, 1] at its start; the events in
        last_events. The tire guard jumps with the road's slope at a step boundary: its side is read again."""
        events = []
        mode = self._sides(z, carried) if self._enabled[:self._nc].any() else carried
        for index in np.flatnonzero(np.array(mode) != np.array(carried)):
            events.append((0.0, int(index), mode[index]))
        elapsed, dt, n = 0.0, self.time_step, self._n
        enabled, guard_inputs = self._enabled, self._guard_inputs
        end_inputs = np.concatenate([z[n:n + self._nc], roads_next, z[n + 2 * self._nc:]])
        while True:
            x_end = self._propagator(mode, dt - elapsed) @ z
            g = self._guard_state @ x_end + guard_inputs @ end_inputs
            wrong = enabled & ((g > 0) != np.array(mode))
            if not wrong.any() or len(events) >= MAX_EVENTS_PER_STEP:
                self.unresolved_steps += wrong.any()
                self.last_events = events
                return x_end, mode
            when, index = self._earliest(z, mode, np.flatnonzero(wrong), dt - elapsed,
                                         events[-1][1] if events else -1)
            x_event = self._propagator(mode, when) @ z if when > 0 else z[:n]
            z = z.copy()
            z[:n] = x_event
            z[n + self._nc:n + 2 * self._nc] += when * z[n + 2 * self._nc:n + 3 * self._nc]
            elapsed += when
            mode = tuple(not v if i == index else v for i, v in enumerate(mode))
            events.append((elapsed, int(index), mode[index]))

    def _earliest(self, z: np.ndarray, mode: tuple, guards, span: float, switched: int) -> tuple[float, int]:
        """The first crossing among `guards` within `span` s of z, propagated in `mode`: (s from z, guard).
        `switched`: the guard whose event z is at (it starts at 0: its next crossing is looked for after it)."""
        n, nc = self._n, self._nc
        m = self._mode(mode)[0]
        sign = np.where(mode, 1.0, -1.0)

        def values(seconds: float) -> np.ndarray:
            zz = z.copy()
            if seconds > 0:
                zz[:n] = scipy.linalg.expm(m * seconds)[:n] @ z
                zz[n + nc:n + 2 * nc] += seconds * z[n + 2 * nc:n + 3 * nc]
            return sign * (self._guards @ zz)  # > 0: on the mode's side
        start, end = values(0.0), values(span)
        best = (span, int(guards[0]))
        for index in guards:
            low = 0.0
            if index == switched and start[index] <= 0:
                low = next((t for t in span * np.logspace(-9, -1, 5) if values(t)[index] > 0), None)
                if low is None:
                    continue  # it stays at 0 (grazing): the end's side is taken at the step's end
            elif start[index] <= 0:
                return 0.0, int(index)
            if end[index] > 0:
                continue
            when = scipy.optimize.brentq(lambda t, i=index: values(t)[i], low, span, xtol=EVENT_TOLERANCE_S)
            best = min(best, (when, int(index)))
        return best

    # physical state ----------------------------------------------------------------
    @property
    def body_position(self) -> np.ndarray:
        return self._x[:self._nb].copy()

    @property
    def body_velocity(self) -> np.ndarray:
        return self._x[self._nb:2 * self._nb].copy()

    @property
    def wheel_displacement(self) -> np.ndarray:
        return self._x[2 * self._nb:2 * self._nb + self._nc].copy()

    @property
    def wheel_velocity(self) -> np.ndarray:
        return self._x[2 * self._nb + self._nc:].copy()

    @property
    def corner_displacement(self) -> np.ndarray:
        return self.layout.geometry @ self._x[:self._nb]

    @property
    def corner_velocity(self) -> np.ndarray:
        return self.layout.geometry @ self._x[self._nb:2 * self._nb]

    @property
    def road_heights(self) -> np.ndarray:
        return self._road.copy()

    @property
    def applied_forces(self) -> np.ndarray:
        return self._force.copy()

    @property
    def mode(self) -> tuple:
        """Each guard's side now (GUARDS order, corner by corner within each)."""
        return self._flags

    @property
    def corner_count(self) -> int:
        return self._nc

    def suspension_forces(self) -> np.ndarray:
        return suspension_forces(self.layout, self.corner_displacement - self.wheel_displacement,
                                 self.corner_velocity - self.wheel_velocity, self._force)

    def body_acceleration(self) -> np.ndarray:
        """q'' at the end of the last step, the held forces still acting."""
        return (self.suspension_forces() @ self.layout.geometry) / self.layout.body_inertia

    def generalized_forces(self) -> np.ndarray:
        return self.layout.geometry.T @ self._force


class NonlinearQuarterCar(PiecewiseLinearCorners):
    """The quarter car's one corner behind QuarterCar's interface (model.py), stepped in Python floats
    away from events (numpy's per-call overhead would be most of a step of four states)."""

    def __init__(self, params, time_step: float = 1e-3):
        self.params = params
        self._rows: dict[tuple, tuple] = {}
        super().__init__(quarter_layout_of(params), time_step)

    def _set_layout(self, layout) -> None:
        super()._set_layout(layout)
        self._rows = {}
        p = self.params
        self._constants = (p.static_tire_load_n, p.tire_stiffness, p.tire_damping, p.bump_stop_clearance,
                           p.rebound_stop_clearance, 1.0 / self.time_step, p.tire_lift_off, bool(self._enabled[3]))
        self._suspension = (p.suspension_stiffness, p.suspension_damping, p.rebound_damping, p.bump_stop_stiffness,
                            p.bump_stop_clearance, p.rebound_stop_stiffness, p.rebound_stop_clearance,
                            p.sprung_mass)

    def set_parameters(self, params) -> None:
        """New parameters from the next step on; the physical state carries over."""
        self._x, self._road, self._force = np.array(self._physical), np.array([self._road_f]), np.array([self._force_f])
        self.params = params
        self.set_layout(quarter_layout_of(params))

    def carry_over(self, other) -> None:
        """The state of another quarter-car integrator (a parameter change that switches integrators)."""
        self._x, self._road_f, self._force_f = np.array(other.physical_state), other.road_height, other.applied_force
        self._road, self._force = np.array([self._road_f]), np.array([self._force_f])
        self._physical = tuple(float(v) for v in self._x)
        self._flags = self._sides(self._augmented(self._x, self._force, self._road, np.zeros(1)), None)

    def reset(self, road_height=0.0) -> None:
        """Static equilibrium over a road at height road_height (all springs at rest)."""
        road_height = float(np.asarray(road_height, dtype=float).reshape(-1)[0])
        super().reset(np.array([road_height]))
        self._physical = tuple(float(v) for v in self._x)
        self._road_f, self._force_f = road_height, 0.0

    def _rows_of(self, mode: tuple) -> tuple:
        rows = self._rows.get(mode)
        if rows is None:
            rows = self._rows[mode] = tuple(map(tuple, self._mode(mode)[1].tolist()))
        return rows

    def step(self, force: float, road_next: float) -> None:
        """Advance from t_k to t_k+1 with force held and the road linear to road_next."""
        x1, v1, x2, v2 = self._physical
        force, road, road_next = float(force), self._road_f, float(road_next)
        w, kt, ct, bump, rebound, inv_dt, lift_off, rebound_damping = self._constants
        slope = (road_next - road) * inv_dt
        mode = self._flags
        if lift_off and (w + kt * (road - x2) + ct * (slope - v2) > 0) != mode[0]:
            mode = None  # the road's slope moved the tire across: the general step reads its side again
        if mode is not None:
            a, b, c, d = (r[0] * x1 + r[1] * v1 + r[2] * x2 + r[3] * v2 + r[4] * force + r[5] * road
                          + r[6] * slope + r[7] for r in self._rows_of(mode))
            if ((lift_off and (w + kt * (road_next - c) + ct * (slope - d) > 0) != mode[0])
                    or (c - a - bump > 0) != mode[1] or (a - c - rebound > 0) != mode[2]
                    or (rebound_damping and (b - d > 0) != mode[3])):
                mode = None
            elif self.last_events:
                self.last_events = []
        if mode is None:  # an event in this step: the general step locates it
            z = np.array([x1, v1, x2, v2, force, road, slope, 1.0])
            x, self._flags = self.advance(z, self._flags, np.array([road_next]))
            a, b, c, d = x.tolist()
        self._physical = (a, b, c, d)
        self._road_f, self._force_f = road_next, force

    @property
    def road_height(self) -> float:
        return self._road_f

    @property
    def applied_force(self) -> float:
        return self._force_f

    @property
    def state(self) -> np.ndarray:
        """Physical state [x1, v1, x2, v2] (m, m/s) at the current time."""
        return np.array(self._physical)

    @property
    def physical_state(self) -> tuple[float, float, float, float]:
        return self._physical

    def body_acceleration(self, state=None) -> float:
        """x1'' at the end of the last step (the held force still acting), in m/s^2."""
        x1, v1, x2, v2 = self._physical if state is None else state
        ks, cs, cr, kb, bump, kr, rebound, mb = self._suspension
        d, rate = x1 - x2, v1 - v2
        # max(0, -d - inf) is 0: a stop that is off adds nothing
        return (-ks * d - (cr if rate > 0 else cs) * rate + self._force_f + kb * max(0.0, -d - bump)
                - kr * max(0.0, d - rebound)) / mb


def quarter_layout_of(params):
    from quartercar_plant.vehicles import quarter_layout  # noqa: PLC0415 - vehicles imports this module

    return quarter_layout(params)
