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
A guard on the mode's side at both ends of a step is looked at within it where it heads for 0 at the start and away
at the end near 0 (may_leave), on GRID points; an excursion between two of them, or one that test passes, is not seen.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from quartercar_plant.model import QuarterCarView, require_positive_finite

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


class CornerStates:
    """The physical state of a corner layout's integrator (here and vehicles.CornerVehicle): its state vector
    _xi starts with [q, q', z], its _roads and _forces are the corners' road and held force; wheel_velocity is
    each integrator's own."""

    @property
    def body_position(self) -> np.ndarray:
        return self._xi[:self._nb].copy()

    @property
    def body_velocity(self) -> np.ndarray:
        return self._xi[self._nb:2 * self._nb].copy()

    @property
    def wheel_displacement(self) -> np.ndarray:
        return self._xi[2 * self._nb:2 * self._nb + self.corner_count].copy()

    @property
    def corner_displacement(self) -> np.ndarray:
        return self.layout.geometry @ self._xi[:self._nb]

    @property
    def corner_velocity(self) -> np.ndarray:
        return self.layout.geometry @ self._xi[self._nb:2 * self._nb]

    @property
    def corner_count(self) -> int:
        return len(self.layout.corners)

    def generalized_forces(self) -> np.ndarray:
        return self.layout.geometry.T @ self._forces

    @property
    def road_heights(self) -> np.ndarray:
        return self._roads.copy()

    @property
    def applied_forces(self) -> np.ndarray:
        return self._forces.copy()


class PiecewiseLinearCorners(CornerStates):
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

    def _mode(self, mode: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M, the rows of e^{M dt} that give x, the guards' rates G M) of a mode, computed once."""
        cached = self._modes.get(mode)
        if cached is None:
            m = self.mode_matrix(mode)
            cached = self._modes[mode] = (m, scipy.linalg.expm(m * self.time_step)[:self._n], self._guards @ m)
        return cached

    # state -------------------------------------------------------------------------
    def reset(self, roads) -> None:
        """Static equilibrium over corner road heights `roads` (in contact, no stop engaged)."""
        roads = np.asarray(roads, dtype=float).reshape(self._nc)
        nb, nc = self._nb, self._nc
        if np.all(roads == roads[0]):
            q = np.zeros(nb)
            q[0] = roads[0]
            self._xi = np.concatenate([q, np.zeros(nb), roads, np.zeros(nc)])
        else:  # uneven ground: the linear model's rest (x' = 0 in the contact mode)
            m = self.mode_matrix((True,) * nc + (False,) * 3 * nc)[:self._n]
            rest = m[:, self._n + nc:self._n + 2 * nc] @ roads
            self._xi = -np.linalg.lstsq(m[:, :self._n], rest, rcond=None)[0]
        self._roads = roads.copy()
        self._forces = np.zeros(nc)
        self._flags = self._sides(self._augmented(self._xi, self._forces, roads, np.zeros(nc)), None)
        self.last_events = []

    def set_layout(self, layout) -> None:
        """New parameters from the next step on; the physical state carries over, the mode is re-read."""
        self._set_layout(layout)
        self._flags = self._sides(self._augmented(self._xi, self._forces, self._roads, np.zeros(self._nc)), None)

    def carry_over(self, other) -> None:
        """The state of another integrator of the same car (a parameter change that switches integrators)."""
        self._roads, self._forces = other.road_heights, other.applied_forces
        self._xi = np.concatenate([other.body_position, other.body_velocity, other.wheel_displacement,
                                  other.wheel_velocity])
        self._flags = self._sides(self._augmented(self._xi, self._forces, self._roads, np.zeros(self._nc)), None)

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
        slopes = (roads_next - self._roads) / self.time_step
        z = self._augmented(self._xi, forces, self._roads, slopes)
        self._xi, self._flags = self.advance(z, self._flags, roads_next)
        self._roads = roads_next
        self._forces = forces

    def advance(self, z: np.ndarray, carried: tuple, roads_next: np.ndarray) -> tuple[np.ndarray, tuple]:
        """x at the step's end and the mode there, from z = [x, F, r, s, 1] at its start; the events in
        last_events. The tire guard jumps with the road's slope at a step boundary: its side is read again."""
        events = []
        mode = self._sides(z, carried) if self._enabled[:self._nc].any() else carried
        for index in np.flatnonzero(np.array(mode) != np.array(carried)):
            events.append((0.0, int(index), mode[index]))
        n, nc, dt = self._n, self._nc, self.time_step
        _, propagator, rates = self._mode(mode)
        z_end = np.concatenate([propagator @ z, z[n:n + nc], roads_next, z[n + 2 * nc:]])
        g = self._guards @ z_end
        if not events and not (self._enabled & ((g > 0) != np.array(mode))).any() and not may_leave(
                mode, self._enabled, self._guards @ z, rates @ z, g, rates @ z_end, dt).any():
            self.last_events = events
            return z_end[:n], mode
        elapsed = 0.0
        while len(events) < MAX_EVENTS_PER_STEP:
            flow = Flow(self._mode(mode)[0], z, dt - elapsed, self._guards)
            found = flow.first_crossing(mode, self._enabled, events[-1][1] if events else -1)
            if found is None:
                self.last_events = events
                return flow.at(dt - elapsed)[:n], mode
            when, index = found
            z = flow.at(when)
            elapsed += when
            mode = tuple(not v if i == index else v for i, v in enumerate(mode))
            events.append((elapsed, int(index), mode[index]))
        self.unresolved_steps += 1
        self.last_events = events
        return Flow(self._mode(mode)[0], z, dt - elapsed, self._guards).at(dt - elapsed)[:n], mode


    @property
    def wheel_velocity(self) -> np.ndarray:
        return self._xi[2 * self._nb + self._nc:].copy()

    @property
    def mode(self) -> tuple:
        """Each guard's side now (GUARDS order, corner by corner within each)."""
        return self._flags

    def suspension_forces(self) -> np.ndarray:
        return suspension_forces(self.layout, self.corner_displacement - self.wheel_displacement,
                                 self.corner_velocity - self.wheel_velocity, self._forces)

    def body_acceleration(self) -> np.ndarray:
        """q'' at the end of the last step, the held forces still acting."""
        return (self.suspension_forces() @ self.layout.geometry) / self.layout.body_inertia


def may_leave(mode, enabled, start, start_rate, end, end_rate, span: float) -> np.ndarray:
    """Guards on the mode's side at both ends of a span that may have left it in between: heading for 0 at
    the start, away at the end, and nearer to 0 than a span at their rate (a parabola through those slopes
    dips at most half that below its ends)."""
    sign = np.where(mode, 1.0, -1.0)
    d0, d1 = sign * start_rate, sign * end_rate
    return (enabled & (d0 < 0) & (d1 > 0)
            & (np.minimum(sign * start, sign * end) < span * np.maximum(-d0, d1)))


SERIES_TOLERANCE = 1e-17  # the series ends where its terms' bound relative to the state is this small
MAX_TERMS = 60
GRID = 16  # points per span at which a flow's guards are looked at: a mode left and re-entered between two is not seen


class Flow:
    """One mode's exact flow from z over [0, span]: z(t) = e^{M t} z as its Taylor series in t/span (summed to
    rounding; e^{M t} itself where the series would need more than MAX_TERMS), and its guards on the way."""

    def __init__(self, m: np.ndarray, z: np.ndarray, span: float, guards: np.ndarray):
        self.m, self.z, self.span, self.guards = m, z, span, guards
        self.terms = _taylor_terms(m * span, z)
        self.guard_terms = None if self.terms is None else self.terms @ guards.T
        self.exponents = None if self.terms is None else np.arange(len(self.terms))

    def at(self, t: float) -> np.ndarray:
        """z(t), the augmented state t s into the span."""
        if t <= 0:
            return self.z.copy()
        if self.terms is None:
            return scipy.linalg.expm(self.m * t) @ self.z
        return (t / self.span) ** self.exponents @ self.terms

    def guard_values(self, t: float) -> np.ndarray:
        if self.guard_terms is None:
            return self.guards @ self.at(t)
        return (t / self.span) ** self.exponents @ self.guard_terms if t > 0 else self.guards @ self.z

    def first_crossing(self, mode: tuple, enabled: np.ndarray, switched: int) -> tuple[float, int] | None:
        """(t, guard) of the first enabled guard to leave the mode's side, None if none does (at GRID points and
        the end). `switched`: the guard whose event z is at: it starts at 0, its next crossing is looked for."""
        sign = np.where(mode, 1.0, -1.0)

        def side(t: float) -> np.ndarray:  # > 0: on the mode's side
            return sign * self.guard_values(t)
        points = np.arange(1, GRID + 1) / GRID
        if self.guard_terms is None:
            grid = np.array([side(u * self.span) for u in points])
        else:  # every guard at every point at once
            grid = sign * ((points[:, None] ** self.exponents) @ self.guard_terms)
        off = enabled & ~np.where(mode, grid > 0, grid >= 0)
        for row in np.flatnonzero(off.any(axis=1)):
            previous, t = (points[row - 1] * self.span if row else 0.0), points[row] * self.span
            wrong = np.flatnonzero(off[row])
            best = None
            for index in wrong:
                low = previous
                if side(low)[index] <= 0:
                    if index != switched or low > 0:
                        return low, int(index)
                    low = next((u for u in t * np.logspace(-9, -1, 5) if side(u)[index] > 0), None)
                    if low is None:
                        continue  # it stays at 0 (grazing): taken at its side at the span's end
                when = _brentq()(lambda u, i=index: side(u)[i], low, t, xtol=EVENT_TOLERANCE_S)
                best = (when, int(index)) if best is None or when < best[0] else best
            if best is not None:
                return best
        return None


def _brentq():
    # imported at the first event: scipy.optimize loads scipy.spatial, which the CLI's option parsing avoids
    from scipy.optimize import brentq  # noqa: PLC0415

    return brentq


def _taylor_terms(a: np.ndarray, z: np.ndarray) -> np.ndarray | None:
    """a^j z / j! for j = 0 .. J (rows), J the first with ||a||^J / J! below SERIES_TOLERANCE (the infinity
    norm bounds every term's size relative to z's), None if that is more than MAX_TERMS."""
    norm, bound, count = float(np.max(np.sum(np.abs(a), axis=1))), 1.0, 0
    while bound > SERIES_TOLERANCE:
        count += 1
        bound *= norm / count
        if count > MAX_TERMS:
            return None
    terms = np.empty((count + 1, z.size))
    terms[0] = z
    for j in range(1, count + 1):
        terms[j] = (a @ terms[j - 1]) / j
    return terms


class NonlinearQuarterCar(QuarterCarView, PiecewiseLinearCorners):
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
        self._leave = (p.suspension_stiffness, p.suspension_damping, p.rebound_damping, p.bump_stop_stiffness,
                       p.rebound_stop_stiffness, 1.0 / p.sprung_mass, 1.0 / p.unsprung_mass, p.static_tire_load_n,
                       p.tire_stiffness, p.tire_damping, p.bump_stop_clearance, p.rebound_stop_clearance,
                       self.time_step, p.tire_lift_off, bool(self._enabled[3]))
        self._suspension = (p.suspension_stiffness, p.suspension_damping, p.rebound_damping, p.bump_stop_stiffness,
                            p.bump_stop_clearance, p.rebound_stop_stiffness, p.rebound_stop_clearance,
                            p.sprung_mass)

    def set_parameters(self, params) -> None:
        """New parameters from the next step on; the physical state carries over."""
        self._xi, self._roads, self._forces = np.array(self._physical), np.array([self._road]), np.array([self._force])
        self.params = params
        self.set_layout(quarter_layout_of(params))

    def carry_over(self, other) -> None:
        """The state of another quarter-car integrator (a parameter change that switches integrators)."""
        self._xi, self._road, self._force = np.array(other.physical_state), other.road_height, other.applied_force
        self._roads, self._forces = np.array([self._road]), np.array([self._force])
        self._physical = tuple(float(v) for v in self._xi)
        self._flags = self._sides(self._augmented(self._xi, self._forces, self._roads, np.zeros(1)), None)

    def reset(self, road_height=0.0) -> None:
        """Static equilibrium over a road at height road_height (all springs at rest)."""
        road_height = float(np.asarray(road_height, dtype=float).reshape(-1)[0])
        super().reset(np.array([road_height]))
        self._physical = tuple(float(v) for v in self._xi)
        self._road, self._force = road_height, 0.0

    def _rows_of(self, mode: tuple) -> tuple:
        rows = self._rows.get(mode)
        if rows is None:
            rows = self._rows[mode] = tuple(map(tuple, self._mode(mode)[1].tolist()))
        return rows

    def step(self, force: float, road_next: float) -> None:
        """Advance from t_k to t_k+1 with force held and the road linear to road_next."""
        x1, v1, x2, v2 = self._physical
        force, road, road_next = float(force), self._road, float(road_next)
        w, kt, ct, bump, rebound, inv_dt, lift_off, rebound_damping = self._constants
        slope = (road_next - road) * inv_dt
        mode = self._flags
        if lift_off and (w + kt * (road - x2) + ct * (slope - v2) > 0) != mode[0]:
            mode = None  # the road's slope moved the tire across: the general step reads its side again
        if mode is not None:
            a, b, c, d = (r[0] * x1 + r[1] * v1 + r[2] * x2 + r[3] * v2 + r[4] * force + r[5] * road
                          + r[6] * slope + r[7] for r in self._rows_of(mode))
            tire = w + kt * (road_next - c) + ct * (slope - d)
            if ((lift_off and (tire > 0) != mode[0]) or (c - a - bump > 0) != mode[1]
                    or (a - c - rebound > 0) != mode[2] or (rebound_damping and (b - d > 0) != mode[3])
                    or self._may_leave(mode, force, slope, x1, v1, x2, v2, road, a, b, c, d, tire)):
                mode = None
            elif self.last_events:
                self.last_events = []
        if mode is None:  # an event in this step: the general step locates it
            z = np.array([x1, v1, x2, v2, force, road, slope, 1.0])
            x, self._flags = self.advance(z, self._flags, np.array([road_next]))
            a, b, c, d = x.tolist()
        self._physical = (a, b, c, d)
        self._road, self._force = road_next, force

    def _may_leave(self, mode, force, slope, x1, v1, x2, v2, road, a, b, c, d, tire_end) -> bool:
        """may_leave for the quarter car in floats: the guards' rates from the accelerations of this mode."""
        ks, cs, cr, kb, kr, inv_mb, inv_mu, w, kt, ct, bump, rebound, dt, lift_off, damping_on = self._leave
        damping = cr if mode[3] else cs
        travel0, travel1, rate0, rate1 = x1 - x2, a - c, v1 - v2, b - d
        if (bump < math.inf and _leaves(mode[1], -travel0 - bump, -rate0, -travel1 - bump, -rate1, dt)) or (
                rebound < math.inf and _leaves(mode[2], travel0 - rebound, rate0, travel1 - rebound, rate1, dt)):
            return True
        if not (lift_off or damping_on):
            return False
        stop0 = (kb * (-travel0 - bump) if mode[1] else 0.0) - (kr * (travel0 - rebound) if mode[2] else 0.0)
        stop1 = (kb * (-travel1 - bump) if mode[1] else 0.0) - (kr * (travel1 - rebound) if mode[2] else 0.0)
        f0 = -ks * travel0 - damping * rate0 + force + stop0
        f1 = -ks * travel1 - damping * rate1 + force + stop1
        tire_start = w + kt * (road - x2) + ct * (slope - v2)
        wheel0 = ((tire_start - w if mode[0] else -w) - f0) * inv_mu
        wheel1 = ((tire_end - w if mode[0] else -w) - f1) * inv_mu
        return ((damping_on and _leaves(mode[3], rate0, f0 * inv_mb - wheel0, rate1, f1 * inv_mb - wheel1, dt))
                or (lift_off and _leaves(mode[0], tire_start, kt * (slope - v2) - ct * wheel0, tire_end,
                                         kt * (slope - d) - ct * wheel1, dt)))

    def body_acceleration(self, state=None) -> float:
        """x1'' at the end of the last step (the held force still acting), in m/s^2."""
        x1, v1, x2, v2 = self._physical if state is None else state
        ks, cs, cr, kb, bump, kr, rebound, mb = self._suspension
        d, rate = x1 - x2, v1 - v2
        # max(0, -d - inf) is 0: a stop that is off adds nothing
        return (-ks * d - (cr if rate > 0 else cs) * rate + self._force + kb * max(0.0, -d - bump)
                - kr * max(0.0, d - rebound)) / mb


def _leaves(side: bool, start: float, start_rate: float, end: float, end_rate: float, span: float) -> bool:
    """may_leave for one guard in floats."""
    if not side:
        start, start_rate, end, end_rate = -start, -start_rate, -end, -end_rate
    return start_rate < 0 < end_rate and min(start, end) < span * max(-start_rate, end_rate)


def quarter_layout_of(params):
    from quartercar_plant.vehicles import quarter_layout  # noqa: PLC0415 - vehicles imports this module

    return quarter_layout(params)
