"""Half car (4 DOF) and full car (7 DOF), exactly discretized like the quarter car (no ROS imports).

A vehicle is a rigid body on corners. Each corner is the quarter car's suspension, wheel and tire;
the body's displacement over corner i is y_i = G_i . q, with q the body coordinates at the centre of
gravity (REP 103 axes: x forward, y left, z up):

    heave z (m, up), pitch theta (rad, about y: positive nose down), roll phi (rad, about x: positive left up)
    y_i = z - x_i theta + y_i_lateral phi,   x_i = +a front, -b rear;  lateral = +t/2 left, -t/2 right

With f_i = -ks_i (y_i - zw_i) - cs_i (y_i' - zw_i') + F_i the suspension force on the body at corner i,

    M q''        = G^T f
    mu_i zw_i''  = -f_i - kt_i (zw_i - r_i) - ct_i (zw_i' - r_i')

As in model.py, the wheel velocity state p_i = mu_i zw_i' - ct_i r_i absorbs the road velocity, so a
road linear between samples (first-order hold) and a held force integrate exactly with the shared
hold_discretization. A single corner with G = [[1]] is the quarter car (a test checks it).

The half car is the vehicle's left half: half the body mass and half the pitch inertia on one front
and one rear corner with per-wheel values. With equal left and right roads and forces the full car
moves exactly like it (roll stays 0), so one set of parameters describes both models.
A rear wheel passes each point of its track wheelbase / vehicle_speed after the front one
(WheelbaseDelay); vehicle_speed 0 is a post rig: every wheel sees its track's road at the same time.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from quartercar_common.settings import POSITIVE, Settings, setting
from quartercar_plant.corner import CornerStates, NonlinearQuarterCar, PiecewiseLinearCorners, suspension_forces
from quartercar_plant.model import (
    CLEARANCE,
    ParameterError,
    QuarterCar,
    QuarterCarParameters,
    hold_discretization,
    nonlinear_corner,
    require_positive_finite,
)

MODELS = ("quarter", "half", "full")
# Corner names are part of the topic contract (/actuator/<corner>/force); "" is the quarter car's one corner.
CORNERS = {"quarter": ("",), "half": ("front", "rear"),
           "full": ("front_left", "front_right", "rear_left", "rear_right")}
# Road tracks: one road for the quarter and half car, one per side for the full car.
TRACKS = {"quarter": ("",), "half": ("",), "full": ("left", "right")}
BODY_COORDINATES = {"quarter": ("body",), "half": ("body_heave", "body_pitch"),
                    "full": ("body_heave", "body_pitch", "body_roll")}


# The nonlinear corner's per-axle settings: VehicleParameters' <axle>_<name> is QuarterCarParameters' <name>.
CORNER_FEATURES = ("tire_lift_off", "bump_stop_clearance", "bump_stop_stiffness", "rebound_stop_clearance",
                   "rebound_stop_stiffness", "suspension_damping_rebound")


@dataclass(frozen=True)
class VehicleParameters(Settings):
    """The whole vehicle; corner values are per wheel. Defaults: a Baja SAE-class car (package README:
    mass, weight bias, wheelbase, tracks and wheel rates from the Baja SAE Design Spec Sheet's sample car;
    unsprung masses, inertias, dampers and tires are estimates)."""

    error = ParameterError
    body_mass: float = setting(207.0, "kg", "sprung mass of the whole vehicle (267 kg with driver - 4 x 15 kg)",
                               **POSITIVE)
    pitch_inertia: float = setting(110.0, "kg m^2", "body about the lateral axis through the centre of gravity",
                                   **POSITIVE)
    roll_inertia: float = setting(25.0, "kg m^2", "body about the longitudinal axis", **POSITIVE)
    front_axle_distance: float = setting(0.816, "m", "a: centre of gravity to front axle", **POSITIVE)
    rear_axle_distance: float = setting(0.962, "m", "b: centre of gravity to rear axle (a + b = 1.778 m wheelbase)",
                                        **POSITIVE)
    front_track_width: float = setting(1.397, "m", "front track width", **POSITIVE)
    rear_track_width: float = setting(1.270, "m", "rear track width", **POSITIVE)
    front_unsprung_mass: float = setting(15.0, "kg", "per wheel", **POSITIVE)
    rear_unsprung_mass: float = setting(15.0, "kg", "per wheel", **POSITIVE)
    front_suspension_stiffness: float = setting(4800.0, "N/m", "per wheel (wheel rate)", **POSITIVE)
    rear_suspension_stiffness: float = setting(7600.0, "N/m", "per wheel", **POSITIVE)
    front_suspension_damping: float = setting(300.0, "N s/m", "per wheel", **POSITIVE)
    rear_suspension_damping: float = setting(350.0, "N s/m", "per wheel", **POSITIVE)
    front_tire_stiffness: float = setting(50000.0, "N/m", "per tire", **POSITIVE)
    rear_tire_stiffness: float = setting(50000.0, "N/m", "per tire", **POSITIVE)
    front_tire_damping: float = setting(100.0, "N s/m", "per tire", **POSITIVE)
    rear_tire_damping: float = setting(100.0, "N s/m", "per tire", **POSITIVE)
    # The nonlinear corner (corner.py) on every wheel, off by default; the stops and rebound damping per axle.
    front_tire_lift_off: bool = setting(False, "", "per tire: it only pushes, the wheel leaves the road where its "
                                        "total force would pull")
    rear_tire_lift_off: bool = setting(False, "", "per tire")
    front_bump_stop_clearance: float = setting(math.inf, "m", "per wheel: compression from static at which the "
                                               "bump stop engages; inf: no stop", **CLEARANCE)
    rear_bump_stop_clearance: float = setting(math.inf, "m", "per wheel; inf: no stop", **CLEARANCE)
    front_bump_stop_stiffness: float = setting(50000.0, "N/m", "per wheel: force per m of penetration", **POSITIVE)
    rear_bump_stop_stiffness: float = setting(50000.0, "N/m", "per wheel", **POSITIVE)
    front_rebound_stop_clearance: float = setting(math.inf, "m", "per wheel: extension from static at which the "
                                                  "rebound stop engages; inf: no stop", **CLEARANCE)
    rear_rebound_stop_clearance: float = setting(math.inf, "m", "per wheel; inf: no stop", **CLEARANCE)
    front_rebound_stop_stiffness: float = setting(50000.0, "N/m", "per wheel", **POSITIVE)
    rear_rebound_stop_stiffness: float = setting(50000.0, "N/m", "per wheel", **POSITIVE)
    front_suspension_damping_rebound: float = setting(0.0, "N s/m", "per wheel, while the suspension extends; 0: "
                                                      "front_suspension_damping", minimum=0.0)
    rear_suspension_damping_rebound: float = setting(0.0, "N s/m", "per wheel, while the suspension extends; 0: "
                                                     "rear_suspension_damping", minimum=0.0)

    @property
    def wheelbase(self) -> float:
        return self.front_axle_distance + self.rear_axle_distance

    def quarter_car(self, axle: str) -> QuarterCarParameters:
        """One wheel of an axle as a quarter car carrying that wheel's static share of the body
        (front: Mb/2 b/L, rear: Mb/2 a/L). The half car decouples into exactly these two when
        pitch_inertia = body_mass a b; their static_tire_load_n is the wheel's static load."""
        if axle not in ("front", "rear"):
            raise ParameterError(f"axle must be front or rear, got {axle!r}")
        share = (self.rear_axle_distance if axle == "front" else self.front_axle_distance) / self.wheelbase
        return QuarterCarParameters(
            sprung_mass=0.5 * self.body_mass * share,
            unsprung_mass=getattr(self, f"{axle}_unsprung_mass"),
            suspension_stiffness=getattr(self, f"{axle}_suspension_stiffness"),
            suspension_damping=getattr(self, f"{axle}_suspension_damping"),
            tire_stiffness=getattr(self, f"{axle}_tire_stiffness"),
            tire_damping=getattr(self, f"{axle}_tire_damping"),
            **{name: getattr(self, f"{axle}_{name}") for name in CORNER_FEATURES})


@dataclass(frozen=True)
class ModelSettings(Settings):
    """Which vehicle the plant integrates, and how fast it drives over the road."""

    error = ParameterError
    model: str = setting("quarter", "", "quarter, half or full car", choices=MODELS, read_only=True)
    vehicle_speed: float = setting(10.0, "m/s", "forward speed: the rear wheels see the road wheelbase/speed "
                                   "later; 0 = post rig", minimum=0.0, read_only=True)

    def wheelbase_delay(self, params: VehicleParameters) -> float:
        """s between the front and the rear wheel passing the same point of a track."""
        return 0.0 if self.vehicle_speed == 0 else params.wheelbase / self.vehicle_speed


@dataclass(frozen=True)
class CornerLayout:
    """A rigid body on corners: everything the equations above need, as arrays."""

    corners: tuple[str, ...]
    body_coordinates: tuple[str, ...]
    body_inertia: np.ndarray          # (n_b,) mass / inertias of q
    geometry: np.ndarray              # (n_c, n_b): y = geometry @ q
    unsprung_mass: np.ndarray         # (n_c,)
    suspension_stiffness: np.ndarray
    suspension_damping: np.ndarray
    tire_stiffness: np.ndarray
    tire_damping: np.ndarray
    # The nonlinear corner (corner.py), per corner; the defaults are the linear model.
    tire_lift_off: np.ndarray | None = None          # bool per corner
    static_tire_load: np.ndarray | None = None       # N, the tire's static load (W of the lift-off rule)
    rebound_damping: np.ndarray | None = None        # N s/m while the suspension extends (None: suspension_damping)
    bump_stop_clearance: np.ndarray | None = None    # m, inf: no stop
    bump_stop_stiffness: np.ndarray | None = None
    rebound_stop_clearance: np.ndarray | None = None
    rebound_stop_stiffness: np.ndarray | None = None

    @property
    def nonlinear(self) -> bool:
        """Whether any corner leaves the linear model (model.nonlinear_corner's rule)."""
        return self.static_tire_load is not None and any(
            nonlinear_corner(*values) for values in zip(
                self.tire_lift_off, self.bump_stop_clearance, self.rebound_stop_clearance, self.suspension_damping,
                self.rebound_damping))


def _nonlinear_fields(quarter_cars: list[QuarterCarParameters]) -> dict:
    """CornerLayout's nonlinear fields from each corner's quarter car."""
    return {"tire_lift_off": np.array([q.tire_lift_off for q in quarter_cars]),
            "static_tire_load": np.array([q.static_tire_load_n for q in quarter_cars]),
            "rebound_damping": np.array([q.rebound_damping for q in quarter_cars]),
            **{name: np.array([getattr(q, name) for q in quarter_cars]) for name in (
                "bump_stop_clearance", "bump_stop_stiffness", "rebound_stop_clearance", "rebound_stop_stiffness")}}


def _axle(corner: str) -> str:
    return corner.split("_")[0]


def corner_quarter_car(params: VehicleParameters, corner: str) -> QuarterCarParameters:
    """A corner of the half or full car (front, rear_left, ...) as a quarter car: its axle's quarter_car, the wheel's
    static share of the body on its own suspension and tire (what a per-corner controller designs on)."""
    return params.quarter_car(_axle(corner))


def corner_layout(model: str, params: VehicleParameters) -> CornerLayout:
    """The half or full car of one vehicle (see the module docstring for signs and the half car's halves)."""
    a, b = params.front_axle_distance, params.rear_axle_distance
    corners = CORNERS[model]
    if model == "half":
        inertia = np.array([0.5 * params.body_mass, 0.5 * params.pitch_inertia])
        geometry = np.array([[1.0, -a], [1.0, b]])
    elif model == "full":
        inertia = np.array([params.body_mass, params.pitch_inertia, params.roll_inertia])
        tf, tr = 0.5 * params.front_track_width, 0.5 * params.rear_track_width
        geometry = np.array([[1.0, -a, tf], [1.0, -a, -tf], [1.0, b, tr], [1.0, b, -tr]])
    else:
        raise ParameterError(f"corner_layout is for the half and full car, got model {model!r}")
    per_corner = {name: np.array([getattr(params, f"{_axle(c)}_{name}") for c in corners])
                  for name in ("unsprung_mass", "suspension_stiffness", "suspension_damping", "tire_stiffness",
                               "tire_damping")}
    nonlinear = _nonlinear_fields([corner_quarter_car(params, c) for c in corners])
    return CornerLayout(corners, BODY_COORDINATES[model], inertia, geometry, **per_corner, **nonlinear)


def quarter_layout(params: QuarterCarParameters) -> CornerLayout:
    """The degenerate case: one corner, the body's heave is its displacement."""
    return CornerLayout(("",), BODY_COORDINATES["quarter"], np.array([params.sprung_mass]), np.eye(1),
                        np.array([params.unsprung_mass]), np.array([params.suspension_stiffness]),
                        np.array([params.suspension_damping]), np.array([params.tire_stiffness]),
                        np.array([params.tire_damping]), **_nonlinear_fields([params]))


def continuous_state_space(layout: CornerLayout) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) for xi = [q, q', zw, p] and u = [F (one per corner), r (one per corner)]."""
    nb, nc = layout.geometry.shape[1], layout.geometry.shape[0]
    g = layout.geometry
    ks, cs = np.diag(layout.suspension_stiffness), np.diag(layout.suspension_damping)
    kt, ct = np.diag(layout.tire_stiffness), np.diag(layout.tire_damping)
    inv_mu = np.diag(1.0 / layout.unsprung_mass)
    inv_m = np.diag(1.0 / layout.body_inertia)
    n = 2 * nb + 2 * nc
    iq, iv, iz, ip = slice(0, nb), slice(nb, 2 * nb), slice(2 * nb, 2 * nb + nc), slice(2 * nb + nc, n)
    # zw' = Mu^-1 p + Mu^-1 Ct r
    dz_state = np.zeros((nc, n))
    dz_state[:, ip] = inv_mu
    dz_road = inv_mu @ ct
    # f = -Ks (G q - zw) - Cs (G q' - zw') + F, as rows over the state and over [F, r]
    f_state = np.zeros((nc, n))
    f_state[:, iq] = -ks @ g
    f_state[:, iv] = -cs @ g
    f_state[:, iz] = ks
    f_state += cs @ dz_state
    f_input = np.hstack([np.eye(nc), cs @ dz_road])
    a = np.zeros((n, n))
    bm = np.zeros((n, 2 * nc))
    a[iq, iv] = np.eye(nb)
    a[iv] = inv_m @ g.T @ f_state
    bm[iv] = inv_m @ g.T @ f_input
    a[iz] = dz_state
    bm[iz, nc:] = dz_road
    # p' = -f - Kt zw + Kt r - Ct zw'
    a[ip] = -f_state - ct @ dz_state
    a[ip, iz] -= kt
    bm[ip] = -f_input
    bm[ip, nc:] += kt - ct @ dz_road
    return a, bm


def body_acceleration(layout: CornerLayout, corner_displacement, corner_velocity, wheel_displacement,
                      wheel_velocity, forces) -> np.ndarray:
    """q'' = M^-1 G^T f from the corners' state and forces; works on one sample (n_c,) or a run (n, n_c),
    so that a recording's pitch and roll accelerations are the plant's own."""
    f = suspension_forces(layout, np.asarray(corner_displacement) - wheel_displacement,
                          np.asarray(corner_velocity) - wheel_velocity, forces)
    return (f @ layout.geometry) / layout.body_inertia


class CornerVehicle(CornerStates):
    """The discrete multi-corner plant: holds the state, advances it one step at a time."""

    def __init__(self, layout: CornerLayout, time_step: float = 1e-3):
        self.time_step = require_positive_finite("time_step", time_step)
        self._set_layout(layout)
        self.reset(np.zeros(len(layout.corners)))

    def _set_layout(self, layout: CornerLayout) -> None:
        self.layout = layout
        self._a, self._b = continuous_state_space(layout)
        phi, g0, g1 = hold_discretization(self._a, self._b, self.time_step)
        nc = len(layout.corners)
        self._phi = phi
        self._gamma_force = g0[:, :nc].copy()
        self._gamma_road0 = (g0[:, nc:] - g1[:, nc:]).copy()
        self._gamma_road1 = g1[:, nc:].copy()
        self._nb = layout.geometry.shape[1]

    def reset(self, roads) -> None:
        """Static equilibrium over corner road heights `roads` (rigid when they are all equal)."""
        roads = np.asarray(roads, dtype=float).reshape(self.corner_count)
        if np.all(roads == roads[0]):
            q = np.zeros(self._nb)
            q[0] = roads[0]   # heave with the road; no pitch, no roll
            self._xi = np.concatenate([q, np.zeros(self._nb), roads, -self.layout.tire_damping * roads])
        else:  # uneven ground: solve A xi + B_road r = 0
            self._xi = -np.linalg.solve(self._a, self._b[:, self.corner_count:] @ roads)
        self._roads = roads.copy()
        self._forces = np.zeros(self.corner_count)

    def set_layout(self, layout: CornerLayout) -> None:
        """New parameters from the next step on; the physical state carries over."""
        q, v, zw, dzw = self.body_position, self.body_velocity, self.wheel_displacement, self.wheel_velocity
        self._set_layout(layout)
        self._xi = np.concatenate([q, v, zw, layout.unsprung_mass * dzw - layout.tire_damping * self._roads])

    def carry_over(self, other) -> None:
        """The state of another integrator of the same car (a parameter change that switches integrators)."""
        self._roads, self._forces = other.road_heights, other.applied_forces
        self._xi = np.concatenate([other.body_position, other.body_velocity, other.wheel_displacement,
                                   self.layout.unsprung_mass * other.wheel_velocity
                                   - self.layout.tire_damping * self._roads])

    def step(self, forces, roads_next) -> None:
        """Advance from t_k to t_k+1 with the forces held and each corner's road linear to roads_next."""
        forces = np.asarray(forces, dtype=float)
        roads_next = np.asarray(roads_next, dtype=float)
        self._xi = (self._phi @ self._xi + self._gamma_force @ forces
                    + self._gamma_road0 @ self._roads + self._gamma_road1 @ roads_next)
        self._roads = roads_next.copy()
        self._forces = forces.copy()

    # physical state --------------------------------------------------------
    @property
    def wheel_velocity(self) -> np.ndarray:
        p = self._xi[2 * self._nb + self.corner_count:]
        return (p + self.layout.tire_damping * self._roads) / self.layout.unsprung_mass

    def body_acceleration(self) -> np.ndarray:
        """q'' (m/s^2, rad/s^2, rad/s^2) at the end of the last step, the held forces still acting."""
        return body_acceleration(self.layout, self.corner_displacement, self.corner_velocity,
                                 self.wheel_displacement, self.wheel_velocity, self._forces)



def corner_vehicle(layout: CornerLayout, time_step: float):
    """The half or full car's integrator: the linear one, unless a corner is nonlinear (corner.py)."""
    return (PiecewiseLinearCorners if layout.nonlinear else CornerVehicle)(layout, time_step)


def quarter_car(params: QuarterCarParameters, time_step: float):
    """The quarter car's integrator: the linear one (model.py), unless its corner is nonlinear (corner.py)."""
    return (NonlinearQuarterCar if params.nonlinear else QuarterCar)(params, time_step)


class WheelbaseDelay:
    """The road under each corner from one road sample per track per step.

    A front wheel sees its track's road as it comes; a rear wheel sees the same road delay_s later,
    read from the history by linear interpolation between samples (the first-order hold the plant
    integrates with). Before the start the road is taken as its first sample (the car stood on it)."""

    def __init__(self, corners: tuple[str, ...], tracks: tuple[str, ...], delay_s: float, time_step: float):
        delay_s = float(delay_s)
        if not (math.isfinite(delay_s) and delay_s >= 0):
            raise ParameterError(f"wheelbase delay must be >= 0 s, got {delay_s}")
        steps = delay_s / time_step
        self.delay_steps = float(round(steps)) if abs(steps - round(steps)) < 1e-9 else steps
        # corner -> (track index, delayed?)
        self._source = []
        for corner in corners:
            side = corner.split("_")[1] if "_" in corner else ""
            self._source.append((tracks.index(side if side in tracks else tracks[0]), _axle(corner) == "rear"))
        self._histories = [deque(maxlen=int(math.ceil(self.delay_steps)) + 2) for _ in tracks]
        self._step = 0

    def reset(self, track_heights) -> np.ndarray:
        self._step = 0
        for history, height in zip(self._histories, track_heights):
            history.clear()
            history.append(float(height))
        return self._corners()

    def advance(self, track_heights) -> np.ndarray:
        """Take the tracks' samples for the next step; return every corner's road at that step."""
        self._step += 1
        for history, height in zip(self._histories, track_heights):
            history.append(float(height))
        return self._corners()

    def _delayed(self, history: deque) -> float:
        position = self._step - self.delay_steps   # in steps since the start
        if position <= 0:
            return history[0]   # still the first sample: the history is longer than the delay
        first = self._step - len(history) + 1      # step index of history[0]
        index = math.floor(position)
        weight = position - index
        low = history[index - first]
        return low if weight == 0 else (1.0 - weight) * low + weight * history[index - first + 1]

    def _corners(self) -> np.ndarray:
        out = np.empty(len(self._source))
        for i, (track, delayed) in enumerate(self._source):
            history = self._histories[track]
            out[i] = self._delayed(history) if delayed and self.delay_steps > 0 else history[-1]
        return out


class VehiclePlant:
    """What the plant node and the offline loop step: the half or full car and its roads.

    The node's view: forces per corner, one road sample per track, the state as joint lists."""

    def __init__(self, model: str, params: VehicleParameters, time_step: float = 1e-3, vehicle_speed: float = 10.0):
        settings = ModelSettings(model=model, vehicle_speed=vehicle_speed)
        if model == "quarter":
            raise ParameterError("VehiclePlant is for the half and full car; the quarter car is QuarterCarPlant")
        self.model, self.params, self.settings = model, params, settings
        self.time_step = require_positive_finite("time_step", time_step)
        self.corners, self.tracks = CORNERS[model], TRACKS[model]
        self.car = corner_vehicle(corner_layout(model, params), self.time_step)
        self.delay = WheelbaseDelay(self.corners, self.tracks, settings.wheelbase_delay(params), self.time_step)
        self.reset([0.0] * len(self.tracks))

    def reset(self, track_heights) -> None:
        self.car.reset(self.delay.reset(track_heights))

    def step(self, forces, track_heights_next) -> None:
        self.car.step(forces, self.delay.advance(track_heights_next))

    def set_parameters(self, params: VehicleParameters) -> None:
        if self.settings.wheelbase_delay(params) != self.settings.wheelbase_delay(self.params):
            raise ParameterError("the axle distances set the wheelbase delay: fixed once the plant runs")
        self.params = params
        layout = corner_layout(self.model, params)
        if layout.nonlinear == isinstance(self.car, PiecewiseLinearCorners):
            self.car.set_layout(layout)
            return
        car = corner_vehicle(layout, self.time_step)  # the state carries over to the other integrator
        car.carry_over(self.car)
        self.car = car

    # the node's view -------------------------------------------------------
    def joint_names(self) -> list[str]:
        return [*BODY_COORDINATES[self.model], *(f"body_{c}" for c in self.corners),
                *(f"wheel_{c}" for c in self.corners)]

    def road_names(self) -> list[str]:
        return [f"road_{c}" for c in self.corners]

    def joint_state(self) -> tuple[list[float], list[float], list[float]]:
        """Positions, velocities and efforts in joint_names order: body coordinates (effort G^T F),
        the body over each corner (effort +F) and each wheel (effort -F)."""
        c = self.car
        force = c.applied_forces
        return ([*c.body_position, *c.corner_displacement, *c.wheel_displacement],
                [*c.body_velocity, *c.corner_velocity, *c.wheel_velocity],
                [*c.generalized_forces(), *force, *(-force)])

    def efforts(self, forces) -> list[float]:
        """joint_state's efforts for other corner forces (the commands, when an actuator model lags them)."""
        forces = np.asarray(forces, dtype=float)
        return [*(self.car.layout.geometry.T @ forces), *forces, *(-forces)]

    @property
    def road_heights(self) -> list[float]:
        return list(self.car.road_heights)

    def imu(self) -> tuple[float, float, float]:
        """(heave acceleration without gravity, roll rate, pitch rate) at the centre of gravity."""
        acceleration = self.car.body_acceleration()
        velocity = self.car.body_velocity
        roll_rate = float(velocity[2]) if self.model == "full" else 0.0
        return float(acceleration[0]), roll_rate, float(velocity[1])

    def divergence(self) -> tuple[float, float, str]:
        """Body - road and wheel - road (m, signed) at the corner farthest from its road, and that corner."""
        road = self.car.road_heights
        body = self.car.corner_displacement - road
        wheel = self.car.wheel_displacement - road
        distance = np.maximum(np.abs(body), np.abs(wheel))
        worst = int(np.argmax(np.where(np.isfinite(distance), distance, np.inf)))
        return float(body[worst]), float(wheel[worst]), self.corners[worst]


class QuarterCarPlant:
    """The quarter car behind the same view, with the quarter car's own messages (bit for bit)."""

    model = "quarter"
    corners, tracks = CORNERS["quarter"], TRACKS["quarter"]

    def __init__(self, params: QuarterCarParameters, time_step: float = 1e-3):
        self.params = params
        self.car = quarter_car(params, time_step)

    def reset(self, track_heights) -> None:
        self.car.reset(track_heights[0])

    def step(self, forces, track_heights_next) -> None:
        self.car.step(forces[0], track_heights_next[0])

    def set_parameters(self, params: QuarterCarParameters) -> None:
        self.params = params
        if params.nonlinear == isinstance(self.car, NonlinearQuarterCar):
            self.car.set_parameters(params)
            return
        car = quarter_car(params, self.car.time_step)  # the state carries over to the other integrator
        car.carry_over(self.car)
        self.car = car

    def joint_names(self) -> list[str]:
        return ["body", "wheel"]

    def road_names(self) -> list[str]:
        return ["road"]

    def joint_state(self):
        x1, v1, x2, v2 = self.car.physical_state
        force = self.car.applied_force
        return [x1, x2], [v1, v2], [force, -force]

    @staticmethod
    def efforts(forces) -> list[float]:
        return [forces[0], -forces[0]]

    @property
    def road_heights(self) -> list[float]:
        return [self.car.road_height]

    def imu(self) -> tuple[float, float, float]:
        return self.car.body_acceleration(), 0.0, 0.0

    def divergence(self) -> tuple[float, float, str]:
        x1, _, x2, _ = self.car.physical_state
        road = self.car.road_height
        return x1 - road, x2 - road, ""


def static_tire_loads(model: str, params: VehicleParameters) -> np.ndarray:
    """Each corner's static tire load in N (its share of the body plus its wheel, times g)."""
    return np.array([corner_quarter_car(params, c).static_tire_load_n for c in CORNERS[model]])


__all__ = ["MODELS", "CORNERS", "TRACKS", "BODY_COORDINATES", "VehicleParameters", "ModelSettings", "CornerLayout",
           "corner_layout", "corner_quarter_car", "quarter_layout", "continuous_state_space", "body_acceleration",
           "CornerVehicle", "WheelbaseDelay",
           "VehiclePlant", "QuarterCarPlant", "static_tire_loads"]
