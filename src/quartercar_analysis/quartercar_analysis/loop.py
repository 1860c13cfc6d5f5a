"""Closed-loop characteristics of the quarter-car force -> body-displacement loop.

Pure functions (no ROS imports).  They reproduce what Simulink's PID Tuner shows
for the report's controllers: the *reference-tracking* step response of the
unity-feedback loop

    T(s) = C(s) G(s) / (1 + C(s) G(s)),      G(s) = X1(s) / F(s)

where G is the force -> sprung-mass (body) displacement transfer function of the
physically correct 2-DOF quarter car (actuator force +F on the body, -F on the
wheel; road input set to zero):

    Mb x1'' = -ks (x1 - x2) - cs (x1' - x2') + F
    Mu x2'' =  ks (x1 - x2) + cs (x1' - x2') - kt (x2 - x3) - ct (x2' - x3') - F

Laplace transform (x3 = 0), with A = Mb s^2 + cs s + ks,
B = Mu s^2 + (cs + ct) s + ks + kt and c = cs s + ks:

    [ A  -c ] [X1]   [ F ]
    [-c   B ] [X2] = [-F ]

    X1 / F = (B - c) / (A B - c^2) = (Mu s^2 + ct s + kt) / (A B - c^2)

DC gain: kt / (ks (ks + kt) - ks^2) = 1 / ks (the force acts between the two
masses, so in steady state only the suspension spring deflects).

Step-response figures follow MATLAB ``stepinfo`` definitions through
python-control ``step_info`` (rise 10-90 % of the final value, settling +-2 % of
the final value, overshoot relative to the final value).  The final value is the
closed-loop DC gain, so a P-only loop (which has a steady-state offset) is
measured against its own final value, not against the unit reference.

Margins come from python-control ``stability_margins`` on the open loop
L = C G; the bandwidth is the first frequency where |T| falls 3 dB below its DC
gain (MATLAB ``bandwidth`` definition).

Controller form (see LOOP.md for the investigation): the default is the
Simulink PID block's *parallel* form, continuous time,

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

from quartercar_plant.model import QuarterCarParameters

__all__ = [
    "PLANT_KEYS",
    "TABLE1_PLANT",
    "SIMULINK_DEFAULT_N",
    "force_to_body_tf",
    "pid_controller_tf",
    "force_to_body_polynomials",
    "open_loop_tf",
    "closed_loop_tf",
    "loop_characteristics",
]

#: Names (SI units) of the plant parameters: the plant model's own.
PLANT_KEYS = QuarterCarParameters.names()

#: The report's Table 1 defaults (the plant model's defaults).
TABLE1_PLANT = QuarterCarParameters().as_dict()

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


def force_to_body_polynomials(plant: Mapping[str, Any]) -> tuple:
    """(numerator, denominator) coefficients of X1/F, highest power first."""
    mb, mu, ks, cs, kt, ctire = _plant_values(plant)
    a = np.array([mb, cs, ks])
    b = np.array([mu, cs + ctire, ks + kt])
    c = np.array([cs, ks])
    den = np.polysub(np.polymul(a, b), np.polymul(c, c))
    num = np.polysub(b, c)  # = [mu, ctire, kt]
    return np.trim_zeros(num, "f"), den


def force_to_body_tf(plant: Mapping[str, Any]) -> ct.TransferFunction:
    """G(s) = X1(s)/F(s) [m/N] for the physically correct quarter car.

    G(s) = (Mu s^2 + ct s + kt) /
           ((Mb s^2 + cs s + ks)(Mu s^2 + (cs+ct) s + ks + kt) - (cs s + ks)^2)

    For Table 1 the denominator is 300*50*(s^4 + 44 s^3 + 4084 s^2 + 15360 s
    + 216000), the report's eq. 19 denominator.
    """
    num, den = force_to_body_polynomials(plant)
    return ct.tf(num, den)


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
def open_loop_tf(plant, kp, ki=0.0, kd=0.0, *, sample_time=None, **controller) -> ct.TransferFunction:
    """L = C G (continuous, or ZOH-discretised plant times discrete C)."""
    g = _normalise(force_to_body_tf(plant))
    if sample_time is not None:
        g = ct.c2d(g, float(sample_time), "zoh")
    c = pid_controller_tf(kp, ki, kd, sample_time=sample_time, **controller)
    return _clean_tf(c * g)


def closed_loop_tf(plant, kp, ki=0.0, kd=0.0, *, sample_time=None, **controller) -> ct.TransferFunction:
    """Reference-tracking loop T = C G / (1 + C G)."""
    lo = open_loop_tf(plant, kp, ki, kd, sample_time=sample_time, **controller)
    num = np.asarray(lo.num[0][0], float)
    den = np.asarray(lo.den[0][0], float)
    return _normalise(ct.tf(num, np.polyadd(den, num), lo.dt))


def _closed_loop_ss(plant, kp, ki=0.0, kd=0.0, *, sample_time=None, **controller) -> ct.StateSpace:
    g = _normalise(force_to_body_tf(plant))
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
    200,000 points or more in a Python loop (about 1.2 s a loop here, 6 s of the study's report). A discrete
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
                integrator_method=integrator_method, filter_method=filter_method)
    loop = open_loop_tf(plant, kp, ki, kd, sample_time=sample_time, **ctrl)
    cl_tf = closed_loop_tf(plant, kp, ki, kd, sample_time=sample_time, **ctrl)
    # state-space copy for poles, DC gain and the step response: products of
    # z-polynomials with roots clustered near z = 1 lose digits, the
    # state-space series/feedback does not.
    cl = _closed_loop_ss(plant, kp, ki, kd, sample_time=sample_time, **ctrl)

    poles = np.asarray(ct.poles(cl), complex)
    poles = poles[np.lexsort((np.imag(poles), np.real(poles)))]
    if sample_time is None:
        stable = bool(np.all(np.real(poles) < 0.0))
    else:
        stable = bool(np.all(np.abs(poles) < 1.0))

    result: dict = {
        "rise_time_s": None,
        "settling_time_s": None,
        "overshoot_pct": None,
        "peak": None,
        "peak_time_s": None,
        "steady_state_value": None,
        "gain_margin_db": None,
        "phase_margin_deg": None,
        "gain_crossover_rad_s": None,
        "phase_crossover_rad_s": None,
        "bandwidth_hz": None,
        "closed_loop_stable": stable,
        "closed_loop_poles": [[float(p.real), float(p.imag)] for p in poles],
        "controller": {
            "kp": float(kp), "ki": float(ki), "kd": float(kd),
            "form": form,
            "N": _resolve_filter(N, derivative_filter_hz),
            "sample_time_s": None if sample_time is None else float(sample_time),
        },
    }
    if sample_time is not None:
        result["controller"]["integrator_method"] = integrator_method
        result["controller"]["filter_method"] = filter_method

    # --- margins of the open loop -----------------------------------------
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, _sm, wpc, wgc, _wms = ct.stability_margins(loop)
    gm = _float_or_none(gm)
    result["gain_margin_db"] = None if gm is None or gm <= 0 else 20.0 * math.log10(gm)
    result["phase_margin_deg"] = _float_or_none(pm)
    result["gain_crossover_rad_s"] = _float_or_none(wgc)
    result["phase_crossover_rad_s"] = _float_or_none(wpc)

    if not stable:
        return result

    # --- step response (stepinfo definitions) -----------------------------
    t = _step_time_vector(poles, sample_time, t_final)
    yfinal = float(np.real(ct.dcgain(cl)))
    y = _step_outputs(cl, t)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        info = ct.step_info(y, t, final_output=yfinal,
                            SettlingTimeThreshold=settling_threshold,
                            RiseTimeLimits=tuple(rise_limits))
    result["rise_time_s"] = _float_or_none(info["RiseTime"])
    result["settling_time_s"] = _float_or_none(info["SettlingTime"])
    result["overshoot_pct"] = _float_or_none(info["Overshoot"])
    result["peak"] = _float_or_none(info["Peak"])
    result["peak_time_s"] = _float_or_none(info["PeakTime"])
    result["steady_state_value"] = _float_or_none(yfinal)

    bw = _bandwidth_rad_s(cl_tf)
    result["bandwidth_hz"] = None if bw is None else bw / (2.0 * math.pi)
    return result
