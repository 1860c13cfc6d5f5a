"""PID gains for a target, like MATLAB's pidtune, on the loop `quartercar loop` analyses.

The loop is L = C G with G = X1/F (quartercar_analysis.loop.force_to_body_tf) and the node's PID
C = kp + ki/s + kd N s/(s + N), N its derivative_filter. Objectives:

- margin: gain crossover at `crossover` rad/s with phase margin `phase_margin`. C(j wc) is then fixed,
  C(j wc) = exp(j (PM - 180 deg)) / G(j wc): two linear equations in (kp, ki, kd). P has one gain
  (only the crossover is set; its phase margin must reach the target), PI is the unique solution,
  PID leaves a segment of kd (kp, ki >= 0), searched (scipy minimize_scalar) for the smallest
  sensitivity peak max |1/(1 + L)| among gains that keep the loop stable with no other crossover
  of smaller margin.
- itae: minimum ITAE (integral of t |e|) of the unit reference step of T = L/(1 + L) over `horizon`,
  with phase margin >= `phase_margin` (unbounded, the best gains grow without limit), searched over
  log-gains (scipy Nelder-Mead).
- ride: minimum ride-and-handling cost on a road whose velocity is white (displacement PSD ~ 1/f^2,
  ISO 8608's waviness 2) between 0.1 and 30 Hz: weighted mean squares of body acceleration,
  suspension travel and dynamic tire force, each relative to the passive suspension's, with the
  same phase-margin bound and search.
The gains are checked with loop_characteristics (python-control margins) before they are returned.

The loop's figures (rise, settling, overshoot) are of a unit step of the reference in that linear loop; a road
run measures x1 against the road's step, a disturbance the PID rejects. road_run runs the tuned gains on the
step road (offline engine) so that both are shown, each said what it is a figure of.
"""
from __future__ import annotations

import itertools
import math
import os
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize
import scipy.signal
import yaml

from quartercar_analysis.frequency_response import LinearController, analytic_transmissibility
from quartercar_analysis.loop import force_to_body_tf, open_loop_tf, pid_controller_tf
from quartercar_analysis.metrics import run_metrics
from quartercar_controller.pid import PidSettings
from quartercar_plant.model import QuarterCarParameters
from quartercar_scenario.loop import characteristics
from quartercar_scenario.offline import run_scenario_offline
from quartercar_scenario.scenario import Scenario
from road_profile.roads import pick_road

OBJECTIVES = ("margin", "itae", "ride")
FORMS = ("p", "pi", "pid")
CROSSOVER_TOLERANCE = 0.01     # relative: the returned crossover is within 1 % of the target
MARGIN_TOLERANCE_DEG = 0.01    # the returned phase margin is at least the target minus this
RIDE_BAND_HZ = (0.1, 30.0)
# What the loop's figures are figures of (characteristics(), plant form "physical", measurement x1).
LOOP_FIGURES = ("the linear loop T = CG/(1+CG): G = X1/F of the physical plant (the plant node's model, +F on the "
                "body and -F on the wheel), C the node's PID measuring x1 (body displacement), continuous time, no "
                "output_limit; rise, settling and overshoot of a unit step of the reference, against T's final value")
# The road run's figures shown beside the loop's: the step response and what limits it.
ROAD_FIGURES = ("rise_time_s", "settling_time_s", "overshoot_pct", "steady_state_error_m", "peak_body_displacement_m",
                "max_suspension_travel_m", "peak_force_n")
_GRID = np.geomspace(1e-3, 1e5, 3000)  # rad/s, for crossovers and the sensitivity peak


class TuneError(ValueError):
    """The target cannot be met or an option is bad; the message says which in one line."""


@dataclass
class TuneTarget:
    objective: str = "margin"
    form: str = "pid"
    crossover: float | None = None          # rad/s, margin
    phase_margin: float | None = None       # deg, default 60; itae/ride: a lower bound
    horizon: float = 10.0                   # s, itae
    weights: tuple[float, float, float] = (1.0, 1.0, 1.0)  # ride: acceleration, travel, tire force

    def __post_init__(self):
        if self.objective not in OBJECTIVES:
            raise TuneError(f"--objective must be one of {', '.join(OBJECTIVES)}, got {self.objective!r}")
        if self.form not in FORMS:
            raise TuneError(f"--form must be one of {', '.join(FORMS)}, got {self.form!r}")
        if self.objective == "margin" and self.crossover is None:
            raise TuneError("--objective margin needs --crossover W (rad/s)")
        if self.phase_margin is None:
            self.phase_margin = 60.0  # pidtune's default; for itae and ride a bound, without which the
            # best gains grow without limit (ITAE) or lose all robustness
        if self.crossover is not None and not (math.isfinite(self.crossover) and self.crossover > 0):
            raise TuneError(f"--crossover must be > 0 rad/s, got {self.crossover}")
        if self.phase_margin is not None and not (0.0 < self.phase_margin < 180.0):
            raise TuneError(f"--phase-margin must be in (0, 180) degrees, got {self.phase_margin}")
        if not (math.isfinite(self.horizon) and self.horizon > 0):
            raise TuneError(f"--horizon must be > 0 s, got {self.horizon}")
        if len(self.weights) != 3 or not all(math.isfinite(w) and w >= 0 for w in self.weights) \
                or not any(self.weights):
            raise TuneError(f"--weights must be three numbers >= 0, not all 0, got {self.weights}")
        if self.objective == "itae" and self.form == "p":
            raise TuneError("--objective itae needs integral action (--form pi or pid): a P loop keeps a "
                            "steady-state error, so its ITAE grows without bound")

    def describe(self) -> str:
        if self.objective == "margin":
            return (f"{self.form.upper()} crossing over at {self.crossover:g} rad/s, "
                    f"phase margin {self.phase_margin:g} deg")
        bound = f", phase margin >= {self.phase_margin:g} deg"
        what = (f"minimum ITAE of the reference step over {self.horizon:g} s" if self.objective == "itae"
                else f"minimum ride cost (weights {', '.join(f'{w:g}' for w in self.weights)})")
        return f"{self.form.upper()}, {what}{bound}"


@dataclass
class TuneResult:
    settings: PidSettings
    target: TuneTarget
    characteristics: dict
    cost: float | None = None
    notes: list[str] = field(default_factory=list)


# --- loop pieces -----------------------------------------------------------------------------------
def _loop_response(plant: QuarterCarParameters, gains, derivative_filter: float, omega: np.ndarray) -> np.ndarray:
    g = force_to_body_tf(plant.as_dict())(1j * omega)
    c = pid_controller_tf(*gains, N=derivative_filter)(1j * omega)
    return np.asarray(c * g, dtype=complex).reshape(omega.shape)


def _crossings(response: np.ndarray) -> np.ndarray:
    """Indices on _GRID where |L| passes through 1."""
    magnitude = np.log(np.abs(response))
    return np.flatnonzero(np.sign(magnitude[:-1]) != np.sign(magnitude[1:]))


def _phase_margins_deg(response: np.ndarray) -> np.ndarray:
    idx = _crossings(response)
    return np.degrees(np.mod(np.angle(response[idx]), 2 * math.pi)) - 180.0 if idx.size else np.array([])


def _stable(plant: QuarterCarParameters, gains, derivative_filter: float) -> bool:
    loop = open_loop_tf(plant.as_dict(), *gains, N=derivative_filter)
    closed = np.polyadd(np.asarray(loop.den[0][0], float), np.asarray(loop.num[0][0], float))
    return bool(np.all(np.real(np.roots(closed)) < 0.0))


def _loop_problem(plant: QuarterCarParameters, gains, derivative_filter: float, crossover: float,
                  phase_margin: float) -> str | None:
    """Why gains that cross over at `crossover` still miss the target, or None: an unstable closed loop,
    or another crossover with less phase margin than this one (python-control reports the least)."""
    if not _stable(plant, gains, derivative_filter):
        return "leaves the closed loop unstable"
    response = _loop_response(plant, gains, derivative_filter, _GRID)
    idx = _crossings(response)
    margins = _phase_margins_deg(response)
    if idx.size == 0:
        return "never crosses over"
    own = int(np.argmin(np.abs(np.log(_GRID[idx] / crossover))))
    if margins[own] < phase_margin - MARGIN_TOLERANCE_DEG:
        return f"has a phase margin of {margins[own]:.1f} deg"
    for i, margin in enumerate(margins):
        if i != own and margin < margins[own] + MARGIN_TOLERANCE_DEG:
            return f"also crosses over at {_GRID[idx[i]]:.3g} rad/s with a phase margin of {margin:.1f} deg"
    return None


def _sensitivity_peak(response: np.ndarray) -> float:
    return float(np.max(np.abs(1.0 / (1.0 + response))))


# --- margin design ---------------------------------------------------------------------------------
def _required_controller(plant: QuarterCarParameters, crossover: float, phase_margin: float) -> complex:
    g = complex(force_to_body_tf(plant.as_dict())(1j * crossover))
    return complex(np.exp(1j * math.radians(phase_margin - 180.0)) / g)


def _margin_gains(plant: QuarterCarParameters, target: TuneTarget, derivative_filter: float):
    wc, pm = target.crossover, target.phase_margin
    needed = _required_controller(plant, wc, pm)
    if target.form == "p":
        kp = 1.0 / abs(complex(force_to_body_tf(plant.as_dict())(1j * wc)))
        reached = 180.0 + math.degrees(np.angle(complex(force_to_body_tf(plant.as_dict())(1j * wc))))
        if reached < pm - MARGIN_TOLERANCE_DEG:
            raise TuneError(f"a P controller crossing over at {wc:g} rad/s (kp {kp:.4g}) has a phase margin of "
                            f"{reached:.1f} deg, below {pm:g}: lower --phase-margin or use --form pi/pid")
        problem = _loop_problem(plant, (kp, 0.0, 0.0), derivative_filter, wc, pm)
        if problem:
            raise TuneError(f"the P controller crossing over at {wc:g} rad/s (kp {kp:.4g}) {problem}: "
                            "choose another --crossover or use --form pi/pid")
        return (kp, 0.0, 0.0), None
    if needed.real < 0:
        raise TuneError(f"no {target.form.upper()} with gains >= 0 gives a phase margin of {pm:g} deg at {wc:g} "
                        f"rad/s (kp would be {needed.real:.4g} < 0): change --phase-margin or --crossover")
    if target.form == "pi":
        kp, ki = needed.real, -wc * needed.imag
        if ki < 0:
            raise TuneError(f"phase margin {pm:g} deg at {wc:g} rad/s needs phase lead (ki would be {ki:.4g} < 0); "
                            "a PI cannot give it: use --form pid or lower --phase-margin")
        problem = _loop_problem(plant, (kp, ki, 0.0), derivative_filter, wc, pm)
        if problem:
            raise TuneError(f"the PI controller meeting the target (kp {kp:.4g}, ki {ki:.4g}) {problem}: "
                            "choose another --crossover or use --form pid")
        return (kp, ki, 0.0), None
    # PID: C(j wc) = kp + ki/(j wc) + kd D, D = N j wc / (j wc + N) = dr + j di with dr, di > 0
    n = derivative_filter
    d = n * 1j * wc / (1j * wc + n)
    kd_low, kd_high = max(0.0, needed.imag / d.imag), needed.real / d.real
    if kd_low > kd_high:
        raise TuneError(f"phase margin {pm:g} deg at {wc:g} rad/s needs more phase lead than a PID with "
                        f"derivative_filter {n:g} rad/s gives with gains >= 0: lower --phase-margin or --crossover")
    response_at = lambda kd: (needed.real - kd * d.real, wc * (kd * d.imag - needed.imag), kd)

    def penalty(kd: float) -> float:
        gains = response_at(kd)
        bad = _loop_problem(plant, gains, n, wc, pm) is not None
        return _sensitivity_peak(_loop_response(plant, gains, n, _GRID)) + (1e6 if bad else 0.0)

    # A coarse scan first: the feasible kd need not form one interval, and minimize_scalar is local.
    scan = np.linspace(kd_low, kd_high, 41)
    costs = np.array([penalty(kd) for kd in scan])
    best = int(np.argmin(costs))
    if costs[best] >= 1e6:
        raise TuneError(f"every PID with crossover {wc:g} rad/s and phase margin {pm:g} deg leaves the closed loop "
                        "unstable or crosses over again with less margin: choose another --crossover")
    lo, hi = scan[max(best - 1, 0)], scan[min(best + 1, scan.size - 1)]
    found = scipy.optimize.minimize_scalar(penalty, bounds=(lo, hi), method="bounded", options={"xatol": 1e-9 * (
        1.0 + hi)})
    kd = found.x if found.fun <= costs[best] else scan[best]
    return response_at(kd), penalty(kd)


# --- cost designs ----------------------------------------------------------------------------------
def _closed_loop_step_error(plant, gains, derivative_filter, time_s) -> np.ndarray:
    """1 - y(t) for the unit reference step of T = L/(1 + L).

    y(t) = C A^-1 (e^{At} - I) B, summed over A's eigenvalues (vectorised over t); scipy's step
    response for a nearly defective A, where the eigenvectors lose the digits."""
    loop = open_loop_tf(plant.as_dict(), *gains, N=derivative_filter)
    num, den = np.asarray(loop.num[0][0], float), np.asarray(loop.den[0][0], float)
    a, b, c, d = scipy.signal.tf2ss(num, np.polyadd(den, num))
    eigenvalues, vectors = np.linalg.eig(a)
    if np.linalg.cond(vectors) < 1e8 and np.all(np.abs(eigenvalues) > 0):
        weights = (c @ vectors)[0] * np.linalg.solve(vectors, b)[:, 0] / eigenvalues
        y = np.real((np.exp(np.multiply.outer(time_s, eigenvalues)) - 1.0) @ weights) + d[0, 0]
    else:
        _, y = scipy.signal.step((a, b, c, d), T=time_s)
    return 1.0 - y


def itae(plant: QuarterCarParameters, gains, derivative_filter: float, horizon: float) -> float:
    """Integral of t |1 - y(t)| for the unit reference step of T = CG/(1+CG), trapezoid rule at 2 ms."""
    t = np.linspace(0.0, horizon, int(round(horizon / 2e-3)) + 1)
    return float(np.trapezoid(t * np.abs(_closed_loop_step_error(plant, gains, derivative_filter, t)), t))


def _ride_spectrum():
    f = np.geomspace(*RIDE_BAND_HZ, 400)
    return f, 1.0 / f ** 2  # road displacement PSD up to a constant: white road velocity


def _ride_mean_squares(plant: QuarterCarParameters, controller: LinearController) -> list[float]:
    f, psd = _ride_spectrum()
    h = analytic_transmissibility(plant, f, controller)
    accel = (2 * math.pi * f) ** 2 * np.abs(h["body"])
    return [float(np.trapezoid(np.abs(x) ** 2 * psd, f)) for x in (accel, h["suspension_travel"], h["tire_force"])]


def ride_cost(plant: QuarterCarParameters, pid: PidSettings, weights, passive: list[float] | None = None) -> float:
    """Weighted mean squares of body acceleration, travel and tire force relative to the passive car's
    (1 = as passive)."""
    passive = passive or _ride_mean_squares(plant, LinearController())
    active = _ride_mean_squares(plant, LinearController(
        pid_controller_tf(pid.kp, pid.ki, pid.kd, N=pid.derivative_filter), pid.measurement))
    return float(sum(w * a / p for w, a, p in zip(weights, active, passive)) / sum(weights))


def _free_gains(form: str) -> tuple[int, ...]:
    return {"p": (0,), "pi": (0, 1), "pid": (0, 1, 2)}[form]


def _cost_gains(plant: QuarterCarParameters, target: TuneTarget, base: PidSettings):
    free = _free_gains(target.form)
    n = base.derivative_filter
    start = np.array([base.kp, base.ki, base.kd], dtype=float)
    start = np.where(start > 0, start, [2000.0, 20000.0, 500.0])  # a stable start for the Table 1 plant

    def gains_of(log_gains):
        gains = np.zeros(3)
        gains[list(free)] = np.exp(log_gains)
        return tuple(gains)

    def cost_of(gains):
        if not np.all(np.isfinite(gains)) or not _stable(plant, gains, n):
            return 1e12
        margins = _phase_margins_deg(_loop_response(plant, gains, n, _GRID))
        if margins.size and margins.min() < target.phase_margin:
            return 1e9 + (target.phase_margin - margins.min())  # leads the search back to the bound
        if target.objective == "itae":
            return itae(plant, gains, n, target.horizon)
        return ride_cost(plant, base.replace(kp=gains[0], ki=gains[1], kd=gains[2]), target.weights, passive)

    def cost(log_gains):
        return cost_of(gains_of(log_gains))

    passive = _ride_mean_squares(plant, LinearController()) if target.objective == "ride" else None

    # Start from the given gains or, if they miss the constraints, the best of a coarse grid around them.
    x0 = np.log(start[list(free)])
    if cost(x0) >= 1e9:
        grid = [x0 + np.log(10.0) * np.array(offsets)
                for offsets in itertools.product((-2, -1, 0, 1, 2), repeat=len(free))]
        x0 = min(grid, key=cost)
        if cost(x0) >= 1e9:
            raise TuneError(f"no gains within 100x of kp {start[0]:g}, ki {start[1]:g}, kd {start[2]:g} keep the loop "
                            f"stable with phase margin >= {target.phase_margin:g} deg; give other starting gains "
                            "with --set kp=.. ki=.. kd=..")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        found = scipy.optimize.minimize(cost, x0, method="Nelder-Mead",
                                        options={"xatol": 1e-3, "fatol": 1e-9, "maxiter": 2000})
    if found.fun >= 1e9:
        raise TuneError("the search found no gains meeting the phase-margin bound")
    gains, notes = list(gains_of(found.x)), []
    for i in free:
        if gains[i] < 1e-6 * start[i]:  # the search drives it toward 0 (it can only approach 0 in log space)
            notes.append(f"{'kp ki kd'.split()[i]} -> 0: the {target.objective} cost is lowest without that term")
            gains[i] = 0.0
    return tuple(gains), float(cost_of(tuple(gains))), notes


# --- the verb's library ----------------------------------------------------------------------------
def tune(plant: QuarterCarParameters, target: TuneTarget, base: PidSettings | None = None) -> TuneResult:
    base = base or PidSettings()
    if base.measurement != "body_displacement":
        raise TuneError("tune designs the body-displacement loop (the one quartercar loop analyses); "
                        f"measurement is {base.measurement!r}")
    if target.objective == "margin":
        (gains, cost), notes = _margin_gains(plant, target, base.derivative_filter), []
    else:
        gains, cost, notes = _cost_gains(plant, target, base)
    kp, ki, kd = (float(max(g, 0.0)) for g in gains)
    settings = base.replace(kp=kp, ki=ki, kd=kd)
    try:
        figures = characteristics(plant, settings)
    except (ArithmeticError, IndexError, ValueError) as error:
        raise TuneError(f"the loop characteristics of kp {kp:.4g}, ki {ki:.4g}, kd {kd:.4g} cannot be computed "
                        f"({error})") from None
    result = TuneResult(settings, target, figures, cost, notes)
    check(result)
    return result


def check(result: TuneResult) -> None:
    """The returned gains must meet the target by python-control's own margins."""
    out, target = result.characteristics, result.target
    if not out["closed_loop_stable"]:
        raise TuneError("the gains found leave the closed loop unstable")
    pm = out["phase_margin_deg"]
    if target.objective != "margin" and pm is not None and pm < target.phase_margin - MARGIN_TOLERANCE_DEG:
        raise TuneError(f"the gains found have a phase margin of {pm:.2f} deg, below {target.phase_margin:g}")
    if target.objective != "margin":
        return
    wgc = out["gain_crossover_rad_s"]
    if wgc is None or abs(wgc / target.crossover - 1.0) > CROSSOVER_TOLERANCE:
        raise TuneError(f"the gains found cross over at {wgc} rad/s, not {target.crossover:g}")
    if pm is None or pm < target.phase_margin - MARGIN_TOLERANCE_DEG:
        raise TuneError(f"the gains found have a phase margin of {pm} deg, below {target.phase_margin:g}")


@dataclass
class RoadRun:
    """The tuned PID on the step road, as `quartercar simulate --controller pid --params FILE` runs it."""
    description: str
    metrics: dict
    simulate_sets: dict  # the plant's --set values the simulate command needs to run the same car


def road_run(plant: QuarterCarParameters, settings: PidSettings, duration: float | None = None) -> RoadRun:
    """The step road with these gains on the offline engine (simulate's default duration unless given)."""
    duration = Scenario().duration if duration is None else duration
    changed = {k: v for k, v in plant.as_dict().items() if v != getattr(QuarterCarParameters(), k)}
    scenario = Scenario(profile="step", controller="pid", duration=duration,
                        sets={**changed, **settings.as_dict()})
    road = pick_road(scenario.profile, scenario.sets)
    t = run_scenario_offline(scenario)
    metrics = run_metrics(t.time_s, t.body_displacement_m, t.wheel_displacement_m, t.body_acceleration_mps2,
                          t.force_n, t.road_m, plant, road)
    height, start = road.plateau()[:2]
    description = (f"the step road ({height:g} m at {start:g} s, {duration:g} s, offline engine) "
                   "with these gains: x1 against the road's step height h, a disturbance the PID returns to 0, so "
                   "overshoot_pct is (peak x1 / h - 1) x 100 and rise_time_s is none while x1 stays below 90 % of h")
    return RoadRun(description, {k: metrics[k] for k in ROAD_FIGURES}, changed)


def _figure(value) -> str:
    return "none" if value is None else f"{value:.4g}"


def params_yaml(result: TuneResult) -> str:
    """A params file for the PID node: `/**: ros__parameters:` with kp, ki, kd and derivative_filter."""
    s = result.settings
    # The PID's other options as the loop was designed with them (output_limit, anti_windup, ...).
    options = {k: v for k, v in s.as_dict().items()
               if k not in ("kp", "ki", "kd", "derivative_filter", "measurement") and v != getattr(PidSettings(), k)}
    header = [f"# quartercar tune: {result.target.describe()}.",
              f"# Loop T = CG/(1+CG), G = X1/F: crossover {_figure(result.characteristics['gain_crossover_rad_s'])} "
              f"rad/s, phase margin {_figure(result.characteristics['phase_margin_deg'])} deg.",
              '# "/**" applies to any node name: quartercar simulate --params FILE, or',
              "# ros2 run quartercar_controller pid_controller --ros-args --params-file FILE"]
    body = {"/**": {"ros__parameters": {"kp": s.kp, "ki": s.ki, "kd": s.kd,
                                        "derivative_filter": s.derivative_filter, **options}}}
    return "\n".join(header) + "\n" + yaml.safe_dump(body, default_flow_style=False, sort_keys=False)



def write_params_file(result: TuneResult, path: str) -> None:
    """Write params_yaml(result) to path, creating its directory."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w", encoding="utf-8") as stream:
        stream.write(params_yaml(result))
