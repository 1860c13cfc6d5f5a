"""tune: the gains it returns meet the target by an independent check (python-control on a loop built here
from the plant's state space); quartercar_cli's tests follow its params file to the PID node."""
import math

import control
import numpy as np
import pytest
import yaml

from quartercar_controller.pid import PidSettings
from quartercar_plant.model import QuarterCarParameters, physical_state_space
from quartercar_scenario.tune import TuneError, TuneTarget, params_yaml, tune

PLANT = QuarterCarParameters()


def independent_loop(plant: QuarterCarParameters, settings: PidSettings):
    """L = C G with G = X1/F from the physical state space and C = kp + ki/s + kd N s/(s + N)."""
    a, b, _, _ = physical_state_space(plant)
    g = control.ss2tf(control.ss(a, b[:, :1], np.array([[1.0, 0.0, 0.0, 0.0]]), 0.0))
    s = control.tf("s")
    n = settings.derivative_filter
    c = settings.kp + settings.ki / s + settings.kd * n * s / (s + n)
    return control.minreal(c * g, verbose=False)


def assert_meets(result, crossover, phase_margin):
    loop = independent_loop(PLANT, result.settings)
    _gm, pm, _wpc, wgc = control.margin(loop)
    assert wgc == pytest.approx(crossover, rel=0.01)
    assert pm >= phase_margin - 0.01
    poles = control.poles(control.feedback(loop, 1))
    assert np.all(np.real(poles) < 0)


@pytest.mark.parametrize("form,crossover,phase_margin", [
    ("pid", 10.0, 60.0), ("pid", 5.0, 75.0), ("pid", 20.0, 45.0), ("pi", 2.0, 89.0), ("pi", 10.0, 30.0),
    ("p", 12.0, 20.0),
])
def test_margin_target_is_met(form, crossover, phase_margin):
    result = tune(PLANT, TuneTarget(form=form, crossover=crossover, phase_margin=phase_margin))
    assert_meets(result, crossover, phase_margin)
    s = result.settings
    assert (s.ki == 0.0) == (form == "p") and (s.kd == 0.0) == (form != "pid")
    assert result.characteristics["gain_crossover_rad_s"] == pytest.approx(crossover, rel=0.01)


def _itae(plant, settings, horizon=10.0):
    t = np.linspace(0.0, horizon, 20001)
    response = control.step_response(control.feedback(independent_loop(plant, settings), 1), t)
    y = np.asarray(response.outputs).reshape(-1)
    return float(np.trapezoid(t * np.abs(1.0 - y), t))


def test_itae_gains_are_a_local_minimum_with_the_phase_margin_bound():
    result = tune(PLANT, TuneTarget(objective="itae", form="pi", phase_margin=60.0))
    s = result.settings
    _gm, pm, _wpc, _wgc = control.margin(independent_loop(PLANT, s))
    assert pm >= 60.0 - 0.01
    best = _itae(PLANT, s)
    assert best == pytest.approx(result.cost, rel=0.01)
    assert best < _itae(PLANT, PidSettings(kp=2044.0, ki=29116.0, kd=0.0))  # better than the report's PI
    for change in ({"kp": s.kp * 1.1}, {"kp": s.kp * 0.9}, {"ki": s.ki * 1.1}, {"ki": s.ki * 0.9}):
        other = s.replace(**change)
        _gm, pm_other, _wpc, _wgc = control.margin(independent_loop(PLANT, other))
        if pm_other >= 60.0:
            assert best <= _itae(PLANT, other) * (1 + 1e-6), change


@pytest.mark.parametrize("target,message", [
    ({"crossover": 50.0, "phase_margin": 60.0}, "needs more phase lead than a PID"),
    ({"crossover": 5.0, "phase_margin": 60.0, "form": "pi"}, "also crosses over at 7.1"),
    ({"crossover": 2.0, "phase_margin": 60.0, "form": "pi"}, "no PI with gains >= 0 gives a phase margin of 60"),
    ({"crossover": 1.0, "phase_margin": 30.0, "form": "p"}, "also crosses over at 9.9"),
    ({"crossover": 20.0, "phase_margin": 60.0, "form": "p"}, "has a phase margin of 3.7 deg, below 60"),
    ({"objective": "margin"}, "needs --crossover"),
    ({"objective": "itae", "form": "p"}, "needs integral action"),
    ({"crossover": -1.0}, "--crossover must be > 0"),
    ({"crossover": 10.0, "phase_margin": 200.0}, r"--phase-margin must be in \(0, 180\)"),
])
def test_infeasible_targets_and_bad_options_are_refused(target, message):
    with pytest.raises(TuneError, match=message):
        tune(PLANT, TuneTarget(**target))


def test_params_yaml_is_the_shipped_format():
    result = tune(PLANT, TuneTarget(crossover=5.0, phase_margin=75.0))
    content = yaml.safe_load(params_yaml(result))
    assert list(content) == ["/**"] and set(content["/**"]["ros__parameters"]) == {"kp", "ki", "kd",
                                                                                   "derivative_filter"}
    assert all(math.isfinite(v) and v >= 0 for v in content["/**"]["ros__parameters"].values())
