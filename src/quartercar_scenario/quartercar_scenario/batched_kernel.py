"""The batched engine's inner loop: many quarter cars, each its own design, through the plant engine's lockstep
sequence (quartercar_plant.engine.run_lockstep over the offline loop's DirectTransport), compiled by numba.

Every operation is the one the single-run code does, in the same order (the plant's rows, the force guard, the
actuator, the ControlSchedule's grid, each controller's update law), so a design's trajectory is the offline run's
to the last bit; numba compiles without fastmath, so nothing is reassociated or fused. Controllers:
passive (KIND_PASSIVE), PID (pid.py, KIND_PID), the hook family (skyhook.py, KIND_HOOK) and LQR (lqr.py, KIND_LQR),
each with its settings in one row of `gains` (batched_layout.py's layouts, filled by batched.py).
"""
from __future__ import annotations

import math

import numba

from quartercar_scenario.batched_layout import (
    ACCELERATION,
    BODY,
    BODY_VELOCITY,
    COMMAND,
    FORCE,
    KIND_HOOK,
    KIND_LQR,
    KIND_PID,
    ROAD,
    STANDARD_GRAVITY,
    WHEEL,
    WHEEL_VELOCITY,
)


@numba.njit(cache=True, inline="always")
def _clip(value, limit):
    """min(max(value, -limit), limit) with Python's semantics (a NaN stays NaN)."""
    low = -limit
    if low > value:
        value = low
    if value > limit:
        value = limit
    return value


@numba.njit(cache=True, inline="always")
def _pid(g, state, x1, x2):
    """PidController.update; state = (integral, filtered derivative, previous error, whether there is one)."""
    integral, derivative, previous, started = state
    error = g[8] - (x1 if g[7] == 0 else x1 - x2)
    if not started:
        previous = error
    n, dt = g[3], g[9]
    derivative = (derivative + n * (error - previous)) / (1.0 + n * dt)
    candidate = integral + g[1] * error * dt
    unclamped = g[0] * error + candidate + g[2] * derivative
    output = _clip(unclamped, g[4])
    saturated = output != unclamped
    if g[5] == 0 and saturated and unclamped * error > 0:
        pass
    elif g[5] == 1:
        integral = candidate + g[6] * (output - unclamped) * dt
    else:
        integral = candidate
    return output, (integral, derivative, error, True)


@numba.njit(cache=True, inline="always")
def _hook(g, v1, v2):
    """HybridController.update and its skyhook and groundhook forms (desired_force, then realizable)."""
    form = g[0]
    if form == 1:
        force = -g[1] * v1
    elif form == 2:
        force = g[2] * v2
    else:
        force = g[3] * (-g[1] * v1) + (1.0 - g[3]) * (g[2] * v2)
    relative = v1 - v2
    if g[4]:
        if force * relative >= 0.0:
            force = 0.0
        elif g[5] > 0.0:
            force = _clip(force, g[5] * abs(relative))
    return _clip(force, g[6])


@numba.njit(cache=True, inline="always")
def _command(kind, g, state, x1, x2, v1, v2, x3):
    """The controller's force, and its new state (the PID's; the others have none)."""
    if kind == KIND_PID:
        return _pid(g, state, x1, x2)
    if kind == KIND_HOOK:
        return _hook(g, v1, v2), state
    if kind == KIND_LQR:
        return _clip(-(g[0] * (x1 - x2) + g[1] * v1 + g[2] * (x2 - x3) + g[3] * v2), g[4]), state
    return g[0], state  # KIND_PASSIVE


@numba.njit(cache=True, inline="always")
def _actuator(force, command, decay, tau, rate, dt, limit):
    """Actuator.step: (the force at the next boundary, the mean force over the step)."""
    if tau > 0:
        target = decay * force + (1.0 - decay) * command
        mean = command + (force - command) * (1.0 - decay) * tau / dt
        if rate > 0 and abs(target - force) > rate * dt:
            target = force + math.copysign(rate * dt, target - force)
            mean = 0.5 * (force + target)
    elif rate > 0:
        change = command - force
        ramp_time = min(abs(change) / rate, dt)
        target = force + math.copysign(rate * ramp_time, change)
        mean = target - (target - force) * ramp_time / (2.0 * dt)
    else:
        target = mean = command
    return _clip(target, limit), _clip(mean, limit)


@numba.njit(cache=True)
def run_designs(rows, car, kind, gains, period_ns, actuator, loop, roads, road_of, dt_ns, dt, steps, out, counts,
                final):
    """Step every design of the chunk through `steps` lockstep steps, stopping a design where it diverges.

    rows (n, 4, 7): each design's plant rows [phi | gamma_force | gamma_road0 | gamma_road1]; car (n, 6):
    [Mb, Mu, ks, cs, ct, modelled]; kind (n,) and gains (n, GAIN_COLUMNS): the controller; period_ns (n,): the
    control period in ns (0: every step); actuator (n, 4): [decay, time constant, rate limit, force limit];
    loop (n, 2): [divergence limit, needs road]; roads (r, steps + 1) and road_of (n,): each design's road samples.
    out (n, COLUMNS, steps) receives the samples; counts (n, 3) the steps run, the rejected and clamped commands;
    final (n, 2) the body's and the wheel's height above the road after the last step (what diverged).
    """
    for i in range(rows.shape[0]):
        r = rows[i]
        mb, mu, ks, cs, ct, modelled = car[i, 0], car[i, 1], car[i, 2], car[i, 3], car[i, 4], car[i, 5]
        decay, tau, rate, limit = actuator[i, 0], actuator[i, 1], actuator[i, 2], actuator[i, 3]
        divergence, needs_road = loop[i, 0], loop[i, 1]
        # The settings as a tuple of locals: read from memory once per design, not once per step.
        g = (gains[i, 0], gains[i, 1], gains[i, 2], gains[i, 3], gains[i, 4], gains[i, 5], gains[i, 6], gains[i, 7],
             gains[i, 8], gains[i, 9])
        road = roads[road_of[i]]
        period = period_ns[i]
        controller = kind[i]
        o = out[i]
        state = (0.0, 0.0, 0.0, False)
        x3 = road[0]
        xi0, xi1, xi2, xi3 = x3, 0.0, x3, -ct * x3
        x1, v1, x2, v2 = xi0, xi1, xi2, (xi3 + ct * x3) / mu
        applied = 0.0
        held = 0.0      # the command the controller holds between its updates
        last_good = 0.0  # the force guard's
        actuator_force = 0.0
        next_ns = 0
        rejected = clamped = 0
        k = 0
        while k < steps:
            time_ns = k * dt_ns
            due = True
            if period != 0:
                due = time_ns >= next_ns
                while next_ns <= time_ns:
                    next_ns += period
            if due:
                held, state = _command(controller, g, state, x1, x2, v1, v2, x3 if needs_road else 0.0)
            acceleration = (-ks * (x1 - x2) - cs * (v1 - v2) + applied) / mb
            o[BODY, k], o[WHEEL, k], o[BODY_VELOCITY, k], o[WHEEL_VELOCITY, k] = x1, x2, v1, v2
            # A run without an actuator or sensor model reports the IMU's acceleration, which carries gravity.
            o[ACCELERATION, k] = acceleration if modelled else (acceleration + STANDARD_GRAVITY) - STANDARD_GRAVITY
            o[FORCE, k], o[COMMAND, k], o[ROAD, k] = applied, held, x3
            command = held
            if not math.isfinite(command):
                rejected += 1
                command = last_good
            elif abs(command) > limit:
                clamped += 1
                command = math.copysign(limit, command)
            last_good = command
            actuator_force, force = _actuator(actuator_force, command, decay, tau, rate, dt, limit)
            x3_next = road[k + 1]
            n0 = r[0, 0] * xi0 + r[0, 1] * xi1 + r[0, 2] * xi2 + r[0, 3] * xi3 + r[0, 4] * force \
                + r[0, 5] * x3 + r[0, 6] * x3_next
            n1 = r[1, 0] * xi0 + r[1, 1] * xi1 + r[1, 2] * xi2 + r[1, 3] * xi3 + r[1, 4] * force \
                + r[1, 5] * x3 + r[1, 6] * x3_next
            n2 = r[2, 0] * xi0 + r[2, 1] * xi1 + r[2, 2] * xi2 + r[2, 3] * xi3 + r[2, 4] * force \
                + r[2, 5] * x3 + r[2, 6] * x3_next
            n3 = r[3, 0] * xi0 + r[3, 1] * xi1 + r[3, 2] * xi2 + r[3, 3] * xi3 + r[3, 4] * force \
                + r[3, 5] * x3 + r[3, 6] * x3_next
            xi0, xi1, xi2, xi3 = n0, n1, n2, n3
            x3 = x3_next
            applied = force
            x1, v1, x2, v2 = xi0, xi1, xi2, (xi3 + ct * x3) / mu
            k += 1
            body, wheel = x1 - x3, x2 - x3
            if not (math.isfinite(body) and math.isfinite(wheel) and max(abs(body), abs(wheel)) <= divergence):
                break
        counts[i, 0], counts[i, 1], counts[i, 2] = k, rejected, clamped
        final[i, 0], final[i, 1] = x1 - x3, x2 - x3
