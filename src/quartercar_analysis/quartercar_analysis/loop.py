"""Closed-loop characteristics of the quarter car's force -> measurement loop.

Pure functions (no ROS imports).  They reproduce what Simulink's PID Tuner shows
for the report's controllers: the *reference-tracking* step response of the
unity-feedback loop

    T(s) = C(s) G(s) / (1 + C(s) G(s)),      G(s) = Y(s) / F(s)

with Y the controller's measurement, body displacement X1 or suspension
deflection X1 - X2, and the road input set to zero.  Two plant forms:

physical (the plant node's model): the force acts between the masses,

    Mb x1'' = -ks (x1 - x2) - cs (x1' - x2') + F
    Mu x2'' =  ks (x1 - x2) + cs (x1' - x2') - kt (x2 - x3) - ct (x2' - x3') - F

report: the report's eqs. 8-13, the same force +F on both masses (the last
term of the second equation is +F).

Laplace transform (x3 = 0), with A = Mb s^2 + cs s + ks,
B = Mu s^2 + (cs + ct) s + ks + kt, c = cs s + ks and D = A B - c^2:

    [ A  -c ] [X1]   [ F ]
    [-c   B ] [X2] = [sF ]      s = -1 (physical) or +1 (report)

    X1 / F = (B + s c) / D          X2 / F = (c + s A) / D

    physical: X1/F = (B - c)/D,  (X1 - X2)/F = (A + B - 2 c)/D
    report:   X1/F = (B + c)/D (eq. 17),  X2/F = (A + c)/D (eq. 18),
              (X1 - X2)/F = (B - A)/D = ((Mu - Mb) s^2 + ct s + kt)/D

D is the report's eq. 19 denominator, 300*50*(s^4 + 44 s^3 + 4084 s^2 +
15360 s + 216000) for Table 1.  Every DC gain is 1/ks except the report's
X1/F, (2 ks + kt)/(ks kt).

Step-response figures follow MATLAB ``stepinfo`` definitions through
python-control ``step_info`` (rise 10-90 % of the final value, settling +-2 % of
the final value, overshoot relative to the final value).  The final value is the
closed-loop DC gain, so a P-only loop (which has a steady-state offset) is
measured against its own final value, not against the unit reference.

Margins come from python-control ``stability_margins`` on the open loop
L = C G; the bandwidth is the first frequency where |T| falls 3 dB below its DC
gain (MATLAB ``bandwidth`` definition).

Controller form (see LOOP.md): the default is the Simulink PID block's
*parallel* form, continuous time,

    C(s) = Kp + Ki / s + Kd s                       (N=None: ideal derivative)
    C(s) = Kp + Ki / s + Kd N s / (s + N)           (filter coefficient N, rad/s)

``form="ideal"`` gives Simulink's ideal form Kp (1 + Ki/s + Kd N s/(s+N)).
``sample_time`` gives a discrete loop: plant discretised with a zero-order hold,
controller discretised like the Simulink discrete PID block (integrator and
filter method "forward_euler" by default, as in Simulink).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from typing import Any

import control as ct
import numpy as np
from scipy.optimize import brentq

from quartercar_plant.model import LINEAR_PARAMETERS, QuarterCarParameters

__all__ = [
    "PLANT_KEYS",
    "TABLE1_PLANT",
    "SIMULINK_DEFAULT_N",
    "PLANT_FORMS",
    "MEASUREMENTS",
    "force_to_body_tf",
    "plant_polynomials",
    "plant_tf",
    "pid_controller_tf",
    "open_loop_tf",
    "closed_loop_tf",
    "loop_characteristics",
]

#: Names (SI units) of the plant parameters: the plant model's own.
PLANT_KEYS = LINEAR_PARAMETERS  # the nonlinear corner's settings have no transfer function

#: The report's Table 1 defaults (the plant model's defaults).
TABLE1_PLANT = {k: v for k, v in QuarterCarParameters().as_dict().items() if k in PLANT_KEYS}

#: How the actuator force enters the plant: between the masses, or +F on both as in the report's eqs. 8-13.
PLANT_FORMS = ("physical", "report")

#: What the loop measures (the PID's `measurement`): x1, or x1 - x2 as the report's controller does.
MEASUREMENTS = ("body_displacement", "suspension_deflection")

#: Simulink PID block default derivative filter coefficient N [rad/s].
SIMULINK_DEFAULT_N = 100.0

_DISCRETE_METHODS = ("forward_euler", "backward_euler", "trapezoidal")
_BANDWIDTH_DROP_DB = -3.0


# --------------------------------------------------------------------------
# plant
# --------------------------------------------------------------------------
def _plant_values(plant: Mapping[str, Any]) -> tuple:
    """The plant's values in PLANT_KEYS order, checked by the plant model (QuarterCarParameters)."""
    missing = [k for k in PLANT_KEYS if k not in plant]
    if missing:
        raise KeyError(f"plant is missing {missing}; expected keys {PLANT_KEYS}")
    params = QuarterCarParameters(**{k: plant[k] for k in PLANT_KEYS})  # raises ParameterError (a ValueError)
    return tuple(getattr(params, k) for k in PLANT_KEYS)


def plant_polynomials(plant: Mapping[str, Any], measurement: str = "body_displacement",
                      plant_form: str = "physical") -> tuple:
    """(numerator, denominator) of G = Y/F, highest power first (Cramer's rule, see the module docstring).

    Parameters
    ----------
    plant : mapping
        PLANT_KEYS in SI units.
    measurement : {"body_displacement", "suspension_deflection"}
        Y = X1 or X1 - X2.
    plant_form : {"physical", "report"}
        -F on the wheel (physical) or +F (the report's eqs. 8-13).

    Raises
    ------
    ValueError
        An unknown measurement or plant form, or a plant value the plant model refuses.
    """
    if measurement not in MEASUREMENTS:
        raise ValueError(f"measurement must be one of {', '.join(MEASUREMENTS)}, got {measurement!r}")
    if plant_form not in PLANT_FORMS:
        raise ValueError(f"plant_form must be one of {', '.join(PLANT_FORMS)}, got {plant_form!r}")
    mb, mu, ks, cs, kt, ctire = _plant_values(plant)
    a = np.array([mb, cs, ks])
    b = np.array([mu, cs + ctire, ks + kt])
    c = np.array([0.0, cs, ks])
    den = np.polysub(np.polymul(a, b), np.polymul(c, c))
    wheel_sign = -1.0 if plant_form == "physical" else 1.0
    x1 = b + wheel_sign * c           # Cramer: | F  -c ; sF  B |
    x2 = c + wheel_sign * a           # Cramer: | A  F ; -c  sF |
    num = x1 if measurement == "body_displacement" else x1 - x2
    return np.trim_zeros(num, "f"), np.trim_zeros(den, "f")


def plant_tf(plant: Mapping[str, Any], measurement: str = "body_displacement",
             plant_form: str = "physical") -> ct.TransferFunction:
    """G(s) = Y(s)/F(s) [m/N] as a python-control transfer function (plant_polynomials)."""
    return ct.tf(*plant_polynomials(plant, measurement, plant_form))


def force_to_body_tf(plant: Mapping[str, Any]) -> ct.TransferFunction:
    """G(s) = X1(s)/F(s) [m/N] of the physical quarter car (the plant node's model).

    G(s) = (Mu s^2 + ct s + kt) /
           ((Mb s^2 + cs s + ks)(Mu s^2 + (cs+ct) s + ks + kt) - (cs s + ks)^2)
    """
    return plant_tf(plant)


# --------------------------------------------------------------------------
# controller
# --------------------------------------------------------------------------
def _resolve_filter(N: float | None, derivative_filter_hz: float | None) -> float | None:
    if N is not None and derivative_filter_hz is not None:
        raise ValueError("give either N (rad/s) or derivative_filter_hz, not both")
    if derivative_filter_hz is not None:
        N = 2.0 * math.pi * float(derivative_filter_hz)
    if N is not None:
        N = float(N)
        if not N > 0 or math.isinf(N):
            raise ValueError("derivative filter coefficient must be positive and finite")
    return N


def _discrete_integrator(ts: float, method: str) -> ct.TransferFunction:
    """Discrete approximation of 1/s used by the Simulink discrete PID block."""
    if method == "forward_euler":
        return ct.tf([ts], [1.0, -1.0], ts)
    if method == "backward_euler":
        return ct.tf([ts, 0.0], [1.0, -1.0], ts)
    if method == "trapezoidal":
        return ct.tf([ts / 2.0, ts / 2.0], [1.0, -1.0], ts)
    raise ValueError(f"unknown discretisation method {method!r}; use one of {_DISCRETE_METHODS}")


def pid_controller_tf(
    kp: float,
    ki: float = 0.0,
    kd: float = 0.0,
    *,
    N: float | None = None,
    derivative_filter_hz: float | None = None,
    form: str = "parallel",
    sample_time: float | None = None,
    integrator_method: str = "forward_euler",
    filter_method: str = "forward_euler",
) -> ct.TransferFunction:
    """PID controller C as a python-control transfer function.

    parallel:  Kp + Ki I + Kd D      ideal:  Kp (1 + Ki I + Kd D)
    with, continuous, I = 1/s and D = s (N=None) or N s/(s+N); discrete
    (sample_time Ts), I = the chosen integrator approximation and
    D = N / (1 + N I_f) (filter) or (z-1)/(Ts z) (unfiltered, backward
    difference).  A continuous ideal derivative makes C improper; C G is
    still proper for this plant (relative degree 2).
    """
    N = _resolve_filter(N, derivative_filter_hz)
    kp, ki, kd = float(kp), float(ki), float(kd)
    if form not in ("parallel", "ideal"):
        raise ValueError("form must be 'parallel' or 'ideal'")

    if sample_time is None:
        dt = 0
        integ = ct.tf([1.0], [1.0, 0.0])
        if N is None:
            deriv = ct.tf([1.0, 0.0], [1.0])
        else:
            deriv = ct.tf([N, 0.0], [1.0, N])
    else:
        ts = float(sample_time)
        if not ts > 0:
            raise ValueError("sample_time must be positive")
        dt = ts
        integ = _discrete_integrator(ts, integrator_method)
        if N is None:
            deriv = ct.tf([1.0, -1.0], [ts, 0.0], ts)
        else:
            # Simulink filtered derivative N / (1 + N If(z)) = feedback(N, If)
            deriv = ct.feedback(ct.tf([N], [1.0], ts), _discrete_integrator(ts, filter_method))

    unit = ct.tf([1.0], [1.0], dt)
    inner_p = 1.0 if form == "ideal" else kp
    c = unit * inner_p
    if ki != 0.0:
        c = c + integ * ki
    if kd != 0.0:
        c = c + deriv * kd
    if form == "ideal":
        c = c * kp
    return _clean_tf(c)


def _clean_tf(sys: ct.TransferFunction) -> ct.TransferFunction:
    """Strip leading zero coefficients left by tf arithmetic."""
    num = np.trim_zeros(np.atleast_1d(np.asarray(sys.num[0][0], float)), "f")
    den = np.trim_zeros(np.atleast_1d(np.asarray(sys.den[0][0], float)), "f")
    if num.size == 0:
        num = np.array([0.0])
    return ct.tf(num, den, sys.dt)


def _normalise(sys: ct.TransferFunction) -> ct.TransferFunction:
    num = np.asarray(sys.num[0][0], float)
    den = np.asarray(sys.den[0][0], float)
    return ct.tf(num / den[0], den / den[0], sys.dt)


# --------------------------------------------------------------------------
# loop
# --------------------------------------------------------------------------
def open_loop_tf(plant, kp, ki=0.0, kd=0.0, *, sample_time=None, measurement="body_displacement",
                 plant_form="physical", **controller) -> ct.TransferFunction:
    """L = C G (continuous, or ZOH-discretised plant times discrete C); G = plant_tf(plant, measurement, plant_form)."""
    g = _normalise(plant_tf(plant, measurement, plant_form))
    if sample_time is not None:
        g = ct.c2d(g, float(sample_time), "zoh")
    c = pid_controller_tf(kp, ki, kd, sample_time=sample_time, **controller)
    return _clean_tf(c * g)


def closed_loop_tf(plant, kp, ki=0.0, kd=0.0, *, sample_time=None, **loop) -> ct.TransferFunction:
    """Reference-tracking loop T = C G / (1 + C G); `loop` as open_loop_tf's."""
    lo = open_loop_tf(plant, kp, ki, kd, sample_time=sample_time, **loop)
    num = np.asarray(lo.num[0][0], float)
    den = np.asarray(lo.den[0][0], float)
    return _normalise(ct.tf(num, np.polyadd(den, num), lo.dt))


def _closed_loop_ss(plant, kp, ki=0.0, kd=0.0, *, sample_time=None, measurement="body_displacement",
                    plant_form="physical", **controller) -> ct.StateSpace:
    g = _normalise(plant_tf(plant, measurement, plant_form))
    c = pid_controller_tf(kp, ki, kd, sample_time=sample_time, **controller)
    if sample_time is None:
        if len(c.num[0][0]) > len(c.den[0][0]):
            # improper C (ideal derivative): realise the proper product C G
            return ct.ss(ct.feedback(_clean_tf(c * g), 1))
        return ct.feedback(ct.ss(c) * ct.ss(g), 1)
    gd = ct.c2d(ct.ss(g), float(sample_time), "zoh")
    return ct.feedback(ct.ss(c) * gd, 1)


def _float_or_none(x) -> float | None:
    try:
        v = float(np.real_if_close(x))
    except (TypeError, ValueError):
        return None
    if math.isnan(v) or math.isinf(v):
        return None
    return v


def _freq_response_mag(sys: ct.TransferFunction, w: np.ndarray) -> np.ndarray:
    num = np.asarray(sys.num[0][0], float)
    den = np.asarray(sys.den[0][0], float)
    if sys.isdtime():
        x = np.exp(1j * w * sys.dt)
    else:
        x = 1j * w
    return np.abs(np.polyval(num, x) / np.polyval(den, x))


def _bandwidth_rad_s(sys: ct.TransferFunction) -> float | None:
    """First frequency where |T| drops 3 dB below |T(0)| (None if never)."""
    dc = _float_or_none(ct.dcgain(sys))
    if dc is None or dc == 0.0:
        return None
    target = abs(dc) * 10.0 ** (_BANDWIDTH_DROP_DB / 20.0)
    w_max = math.pi / sys.dt if sys.isdtime() else 1e6
    w = np.logspace(-4, math.log10(w_max), 20000)
    if sys.isdtime():
        w = w[w < w_max]
    below = np.nonzero(_freq_response_mag(sys, w) < target)[0]
    if below.size == 0:
        return None
    i = int(below[0])
    if i == 0:
        return float(w[0])
    f = lambda x: float(_freq_response_mag(sys, np.array([x]))[0] - target)
    return float(brentq(f, w[i - 1], w[i], xtol=1e-12, rtol=1e-12))


def _step_time_vector(poles: np.ndarray, sample_time: float | None,
                      t_final: float | None) -> np.ndarray:
    if t_final is None:
        slow = np.abs(np.real(poles))
        if sample_time is not None:
            # equivalent continuous decay rates of z-plane poles
            with np.errstate(divide="ignore"):
                slow = -np.log(np.maximum(np.abs(poles), 1e-300)) / sample_time
        slow = slow[slow > 1e-9]
        t_final = 20.0 if slow.size == 0 else min(max(20.0, 12.0 / float(slow.min())), 600.0)
    if sample_time is not None:
        n = int(round(t_final / sample_time))
        return np.arange(n + 1) * float(sample_time)
    n = int(min(max(200_000, t_final / 1e-4), 1_000_000))
    return np.linspace(0.0, float(t_final), n + 1)


def _step_outputs(cl, t: np.ndarray) -> np.ndarray:
    """The unit step response of the stable SISO loop `cl` at times t.

    A continuous loop with distinct modes is evaluated from its modes, at every time at once:
    y(t) = D + sum_i (C v_i)(w_i B) (exp(lambda_i t) - 1) / lambda_i. python-control's step_response steps
    200,000 points or more in a Python loop, which was most of the study report's time. A discrete
    loop, or one whose modes are nearly dependent, goes to step_response.
    """
    if ct.isctime(cl, strict=True):
        sys = ct.ss(cl)
        a, b, c, d = (np.asarray(m, float) for m in (sys.A, sys.B, sys.C, sys.D))
        lam, v = np.linalg.eig(a)
        if a.size and np.all(np.abs(lam) > 1e-12) and np.linalg.cond(v) < 1e8:
            gains = (c[0] @ v) * np.linalg.solve(v, b[:, 0]) / lam
            return np.real(d[0, 0] + np.expm1(np.outer(t, lam)) @ gains)
    return np.asarray(ct.step_response(cl, t).outputs, float).reshape(-1)


def loop_characteristics(
    plant: Mapping[str, Any],
    kp: float,
    ki: float = 0.0,
    kd: float = 0.0,
    *,
    N: float | None = None,
    derivative_filter_hz: float | None = None,
    form: str = "parallel",
    sample_time: float | None = None,
    integrator_method: str = "forward_euler",
    filter_method: str = "forward_euler",
    measurement: str = "body_displacement",
    plant_form: str = "physical",
    t_final: float | None = None,
    settling_threshold: float = 0.02,
    rise_limits: tuple = (0.1, 0.9),
) -> dict:
    """Reference-tracking characteristics of the unity-feedback loop C G.

    Parameters
    ----------
    plant : mapping with PLANT_KEYS (SI units).
    kp, ki, kd : PID gains (parallel form by default: Kp + Ki/s + Kd s).
    N / derivative_filter_hz : derivative filter pole (rad/s, or Hz);
        None (default) = ideal derivative, which reproduces the report best.
    form : "parallel" (default) or "ideal".
    sample_time : None for continuous time; else Ts [s] for a ZOH plant and a
        discrete Simulink-style PID (integrator_method / filter_method).
    measurement : "body_displacement" (X1, default) or "suspension_deflection" (X1 - X2).
    plant_form : "physical" (default, the plant node's model) or "report" (+F on both masses).
    t_final : step-response horizon [s]; default from the slowest pole.

    Returns a JSON-friendly dict (floats, None when undefined, never NaN):
    rise_time_s, settling_time_s, overshoot_pct, peak, peak_time_s,
    steady_state_value (step-response final value = DC gain of T),
    gain_margin_db, phase_margin_deg, gain_crossover_rad_s,
    phase_crossover_rad_s, bandwidth_hz, closed_loop_stable,
    closed_loop_poles ([re, im] pairs; z-plane when sample_time is set),
    plus a description of the controller used.  Step-response figures and
    bandwidth are None when the closed loop is unstable.
    """
    ctrl = dict(N=N, derivative_filter_hz=derivative_filter_hz, form=form,
                integrator_method=integrator_method, filter_method=filter_method,
                measurement=measurement, plant_form=plant_form)
    loop = open_loop_tf(plant, kp, ki, kd, sample_time=sample_time, **ctrl)
    cl_tf = closed_loop_tf(plant, kp, ki, kd, sample_time=sample_time, **ctrl)
    # state-space copy for poles, DC gain and the step response: products of
    # z-polynomials with roots clustered near z = 1 lose digits, the
    # state-space series/feedback does not.
    cl = _closed_loop_ss(plant, kp, ki, kd, sample_time=sample_time, **ctrl)
    poles, stable = _sorted_poles(cl, sample_time)

    result: dict = {key: None for key in STEP_KEYS + MARGIN_KEYS + ("bandwidth_hz",)}
    result["closed_loop_stable"] = stable
    result["closed_loop_poles"] = [[float(p.real), float(p.imag)] for p in poles]
    result["controller"] = _controller_description(kp, ki, kd, form, N, derivative_filter_hz, sample_time,
                                                   integrator_method, filter_method)
    result.update(_margins(loop))
    if not stable:
        return result
    result.update(_step_characteristics(cl, poles, sample_time, t_final, settling_threshold, rise_limits))
    bw = _bandwidth_rad_s(cl_tf)
    result["bandwidth_hz"] = None if bw is None else bw / (2.0 * math.pi)
    return result


STEP_KEYS = ("rise_time_s", "settling_time_s", "overshoot_pct", "peak", "peak_time_s", "steady_state_value")
MARGIN_KEYS = ("gain_margin_db", "phase_margin_deg", "gain_crossover_rad_s", "phase_crossover_rad_s")


def _sorted_poles(cl, sample_time: float | None) -> tuple[np.ndarray, bool]:
    """The closed loop's poles by real then imaginary part, and whether all are stable (s- or z-plane)."""
    poles = np.asarray(ct.poles(cl), complex)
    poles = poles[np.lexsort((np.imag(poles), np.real(poles)))]
    if sample_time is None:
        return poles, bool(np.all(np.real(poles) < 0.0))
    return poles, bool(np.all(np.abs(poles) < 1.0))


def _controller_description(kp, ki, kd, form, N, derivative_filter_hz, sample_time, integrator_method,
                            filter_method) -> dict:
    description = {
        "kp": float(kp), "ki": float(ki), "kd": float(kd),
        "form": form,
        "N": _resolve_filter(N, derivative_filter_hz),
        "sample_time_s": None if sample_time is None else float(sample_time),
    }
    if sample_time is not None:
        description["integrator_method"] = integrator_method
        description["filter_method"] = filter_method
    return description


def _margins(loop) -> dict:
    """Gain and phase margins of the open loop and their crossover frequencies (None where undefined)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, _sm, wpc, wgc, _wms = ct.stability_margins(loop)
    gm = _float_or_none(gm)
    return {"gain_margin_db": None if gm is None or gm <= 0 else 20.0 * math.log10(gm),
            "phase_margin_deg": _float_or_none(pm),
            "gain_crossover_rad_s": _float_or_none(wgc),
            "phase_crossover_rad_s": _float_or_none(wpc)}


def _step_characteristics(cl, poles, sample_time, t_final, settling_threshold, rise_limits) -> dict:
    """The stable closed loop's step response figures, by stepinfo's definitions."""
    t = _step_time_vector(poles, sample_time, t_final)
    yfinal = float(np.real(ct.dcgain(cl)))
    y = _step_outputs(cl, t)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        info = ct.step_info(y, t, final_output=yfinal,
                            SettlingTimeThreshold=settling_threshold,
                            RiseTimeLimits=tuple(rise_limits))
    return {"rise_time_s": _float_or_none(info["RiseTime"]),
            "settling_time_s": _float_or_none(info["SettlingTime"]),
            "overshoot_pct": _float_or_none(info["Overshoot"]),
            "peak": _float_or_none(info["Peak"]),
            "peak_time_s": _float_or_none(info["PeakTime"]),
            "steady_state_value": _float_or_none(yfinal)}
