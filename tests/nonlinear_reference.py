"""An independent reference for the nonlinear corner: scipy's solve_ivp on the physical equations.

Written from the equations alone (the plant's matrices, modes and event code are not used): body
coordinates q (heave, pitch, roll as the car has them), the body over corner i y_i = G_i q, wheels z_i, road
r_i linear between samples, each corner's force held over each step:

    f_i = -ks d - c(d') d' + F_i + kb max(0, -d - cb) - kr max(0, d - cr),   d = y_i - z_i
    M q'' = G^T f,   mu z_i'' = -f_i + max(0, W_i + kt (r_i - z_i) + ct (r_i' - z_i')) - W_i

integrated at rtol 1e-11 over each run of steps that hold the same force and road slope (one step where they
change), stopping at every guard crossing (terminal events) and starting again from it, so that no step of the
integrator straddles a kink.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

G = 9.80665


@dataclass
class Corners:
    geometry: np.ndarray     # (n_c, n_b)
    inertia: np.ndarray      # (n_b,)
    mu: np.ndarray
    ks: np.ndarray
    cs: np.ndarray
    cr: np.ndarray
    kt: np.ndarray
    ct: np.ndarray
    load: np.ndarray         # W_i
    lift_off: np.ndarray
    bump_clearance: np.ndarray
    bump_stiffness: np.ndarray
    rebound_clearance: np.ndarray
    rebound_stiffness: np.ndarray


def quarter(mb=300.0, mu=50.0, ks=18000.0, cs=1200.0, kt=180000.0, ct=800.0, lift_off=True, cb=math.inf,
            kb=2e5, cr_clearance=math.inf, kr=1e5, c_rebound=None) -> Corners:
    one = np.ones(1)
    return Corners(np.eye(1), np.array([mb]), mu * one, ks * one, cs * one, (c_rebound or cs) * one, kt * one,
                   ct * one, np.array([(mb + mu) * G]), np.array([lift_off]), cb * one, kb * one,
                   cr_clearance * one, kr * one)


def half(body_mass=207.0, pitch_inertia=110.0, a=0.816, b=0.962, mu=15.0, ks=(4800.0, 7600.0), cs=(300.0, 350.0),
         kt=50000.0, ct=100.0, lift_off=True, cb=math.inf, kb=5e4, cr_clearance=math.inf, kr=5e4,
         c_rebound=None) -> Corners:
    length = a + b
    share = np.array([b, a]) / length * 0.5 * body_mass
    two = np.ones(2)
    cs = np.array(cs)
    return Corners(np.array([[1.0, -a], [1.0, b]]), np.array([0.5 * body_mass, 0.5 * pitch_inertia]), mu * two,
                   np.array(ks), cs, cs if c_rebound is None else np.array(c_rebound), kt * two, ct * two,
                   (share + mu) * G, np.array([lift_off] * 2), cb * two, kb * two, cr_clearance * two, kr * two)


def full(body_mass=207.0, pitch_inertia=110.0, roll_inertia=25.0, a=0.816, b=0.962, front_track=1.397,
         rear_track=1.270, mu=15.0, ks=(4800.0, 7600.0), cs=(300.0, 350.0), kt=50000.0, ct=100.0, lift_off=True,
         cb=math.inf, kb=5e4, cr_clearance=math.inf, kr=5e4, c_rebound=None) -> Corners:
    length = a + b
    tf, tr = front_track / 2, rear_track / 2
    geometry = np.array([[1.0, -a, tf], [1.0, -a, -tf], [1.0, b, tr], [1.0, b, -tr]])
    axle = [0, 0, 1, 1]
    share = np.array([b, b, a, a]) / length * 0.5 * body_mass
    four = np.ones(4)
    ks, cs = np.array(ks)[axle], np.array(cs)[axle]
    return Corners(geometry, np.array([body_mass, pitch_inertia, roll_inertia]), mu * four, ks, cs,
                   cs if c_rebound is None else np.array(c_rebound)[axle], kt * four, ct * four, (share + mu) * G,
                   np.array([lift_off] * 4), cb * four, kb * four, cr_clearance * four, kr * four)


def _guards(car: Corners, x, road, slope) -> np.ndarray:
    nb, nc = car.geometry.shape[1], car.geometry.shape[0]
    q, dq, z, dz = x[:nb], x[nb:2 * nb], x[2 * nb:2 * nb + nc], x[2 * nb + nc:]
    d, rate = car.geometry @ q - z, car.geometry @ dq - dz
    tire = car.load + car.kt * (road - z) + car.ct * (slope - dz)
    values = np.concatenate([np.where(car.lift_off, tire, 1.0), -d - car.bump_clearance, d - car.rebound_clearance,
                             np.where(car.cr != car.cs, rate, 1.0)])
    return np.where(values == 0, -1e-300, values)  # 0 is on the guard's negative side (at rest: no event)


def _rhs(car: Corners, forces, road0, slope, t0):
    nb, nc = car.geometry.shape[1], car.geometry.shape[0]

    def rhs(t, x):
        q, dq, z, dz = x[:nb], x[nb:2 * nb], x[2 * nb:2 * nb + nc], x[2 * nb + nc:]
        road = road0 + slope * (t - t0)
        d, rate = car.geometry @ q - z, car.geometry @ dq - dz
        damping = np.where(rate > 0, car.cr, car.cs)
        f = (-car.ks * d - damping * rate + forces + car.bump_stiffness * np.maximum(0.0, -d - car.bump_clearance)
             - car.rebound_stiffness * np.maximum(0.0, d - car.rebound_clearance))
        tire = car.load + car.kt * (road - z) + car.ct * (slope - dz)
        tire = np.where(car.lift_off, np.maximum(0.0, tire), tire)
        return np.concatenate([dq, (car.geometry.T @ f) / car.inertia, dz, (-f + tire - car.load) / car.mu])
    return rhs


@dataclass
class Reference:
    states: np.ndarray       # (n, 2 n_b + 2 n_c): [q, q', z, z'] at each sample
    airborne_s: np.ndarray   # (n_c,): time each tire carried no load
    any_airborne_s: float    # time at least one did
    contacts: dict           # {"bump_stop": engagements of every corner's, "rebound_stop": ...}


def reference(car: Corners, roads: np.ndarray, forces: np.ndarray, time_step: float) -> Reference:
    """From rest on roads[0], with roads (n, n_c) at the samples and forces (n, n_c) held over the step from
    each sample."""
    nb, nc = car.geometry.shape[1], car.geometry.shape[0]
    n = roads.shape[0]
    x = np.concatenate([np.zeros(nb), np.zeros(nb), roads[0], np.zeros(nc)])
    if np.all(roads[0] == roads[0, 0]):
        x[0] = roads[0, 0]
    else:
        raise ValueError("the reference starts on level ground")
    out = np.empty((n, x.size))
    out[0] = x
    airborne = np.zeros(nc)
    any_airborne = 0.0
    contacts = {"bump_stop": int(np.count_nonzero(_guards(car, x, roads[0], 0.0)[nc:2 * nc] > 0)),
                "rebound_stop": int(np.count_nonzero(_guards(car, x, roads[0], 0.0)[2 * nc:3 * nc] > 0))}
    k = 0
    while k < n - 1:
        # The steps from k that hold the same force and road slope are one piece of the same equations.
        slope, m = (roads[k + 1] - roads[k]) / time_step, k + 1
        while m < n - 1 and np.array_equal(forces[m], forces[k]) and np.array_equal(
                (roads[m + 1] - roads[m]) / time_step, slope):
            m += 1
        t0, t1 = k * time_step, m * time_step
        rhs = _rhs(car, forces[k], roads[k], slope, t0)
        t, held, stalls = t0, {}, 0
        while t < t1:
            events = [_event(car, i, held.get(i), t, roads[k], slope, t0) for i in range(4 * nc)]
            sol = solve_ivp(rhs, (t, t1), x, method="DOP853", rtol=1e-11, atol=1e-13, events=events,
                            dense_output=True)
            t_end = sol.t[-1]
            middle = 0.5 * (t + t_end)
            sides = np.sign(_guards(car, sol.sol(middle), roads[k] + slope * (middle - t0), slope))
            off = car.lift_off & (sides[:nc] < 0)
            airborne += (t_end - t) * off
            any_airborne += (t_end - t) * off.any()
            # The guard that stopped the integration starts the next piece at 0, heading to its other side.
            held = {i: -sides[i] for i, times in enumerate(sol.t_events) if len(times)}
            for i, side in held.items():
                if side > 0 and nc <= i < 3 * nc:
                    contacts["bump_stop" if i < 2 * nc else "rebound_stop"] += 1
            stalls = stalls + 1 if t_end <= t else 0  # a guard leaving 0 at the piece's start: held from now on
            if stalls > 4 * nc:
                raise RuntimeError(f"the reference makes no progress at t={t}")
            for j in range(k + 1, m + 1):
                if t < j * time_step <= t_end:
                    out[j] = sol.y[:, -1] if j * time_step == t_end else sol.sol(j * time_step)
            x, t = sol.y[:, -1], t_end
        k = m
    return Reference(out, airborne, any_airborne, contacts)


def _event(car: Corners, index: int, side, start: float, road0, slope, t0):
    """Guard `index` as a terminal event; held at `side` for the first ns of a piece that starts on it."""
    def guard(t, x):
        if side is not None and t - start < 1e-9:
            return side
        return _guards(car, x, road0 + slope * (t - t0), slope)[index]
    guard.terminal = True
    return guard
