"""Transmissibility: the analytic curves against closed forms, the estimators against the analytic curves."""
import math

import numpy as np
import pytest

from quartercar_analysis.frequency_response import (
    RESPONSES,
    LinearController,
    analytic_transmissibility,
    h1_estimate,
    multisine_estimate,
    settle_time,
)
from quartercar_analysis.loop import force_to_body_tf, pid_controller_tf
from quartercar_analysis.offline import run_offline
from quartercar_controller.passive import PassiveController
from quartercar_controller.pid import PidController, PidSettings
from quartercar_plant.model import QuarterCarParameters
from road_profile.roads import make_road

PLANT = QuarterCarParameters()
FREQUENCIES = np.geomspace(0.1, 50.0, 60)


def _passive_closed_form(p: QuarterCarParameters, f):
    """Laplace transform of the two equations of motion with F = 0, solved by Cramer's rule."""
    s = 2j * math.pi * f
    body = p.sprung_mass * s ** 2 + p.suspension_damping * s + p.suspension_stiffness
    coupling = p.suspension_damping * s + p.suspension_stiffness
    tire = p.tire_damping * s + p.tire_stiffness
    wheel = p.unsprung_mass * s ** 2 + coupling + tire
    det = body * wheel - coupling ** 2
    x1, x2 = coupling * tire / det, body * tire / det
    return {"body": x1, "suspension_travel": x1 - x2, "tire_force": tire * (x2 - 1.0)}


def test_passive_curves_match_the_closed_form():
    ours = analytic_transmissibility(PLANT, FREQUENCIES)
    reference = _passive_closed_form(PLANT, FREQUENCIES)
    for name in RESPONSES:
        np.testing.assert_allclose(ours[name], reference[name], rtol=1e-9)
    assert abs(ours["body"][0]) == pytest.approx(1.0, abs=0.01)  # a slow road is followed
    # body resonance: near sqrt(ks/Mb)/(2 pi) = 1.23 Hz
    fine = np.linspace(0.8, 2.0, 1201)
    peak = fine[np.argmax(np.abs(analytic_transmissibility(PLANT, fine)["body"]))]
    assert 1.1 < peak < 1.3


def test_closed_loop_body_curve_is_the_passive_one_over_one_plus_cg():
    c = pid_controller_tf(2044.0, 29116.0, 500.0, N=100.0)
    ours = analytic_transmissibility(PLANT, FREQUENCIES, LinearController(c))["body"]
    s = 2j * math.pi * FREQUENCIES
    loop = np.asarray(c(s)) * np.asarray(force_to_body_tf(PLANT.as_dict())(s))
    np.testing.assert_allclose(ours, _passive_closed_form(PLANT, FREQUENCIES)["body"] / (1.0 + loop), rtol=1e-9)
    # integral action on x1: a slow road no longer lifts the body
    assert abs(analytic_transmissibility(PLANT, [0.01], LinearController(c))["body"][0]) < 0.05


@pytest.mark.parametrize("name,controller,model", [
    ("passive", PassiveController(), LinearController()),
    ("pid", PidController(PidSettings(), 1e-3), LinearController(pid_controller_tf(2044.0, 29116.0, 500.0, N=100.0))),
])
def test_multisine_estimate_of_an_offline_run_matches_the_model(name, controller, model):
    road = make_road("multisine", start_time=0.0, amplitude=0.01, multisine_period=2.0,
                        multisine_min_frequency=0.5, multisine_max_frequency=25.0, multisine_tones=20)
    frequency, _, _ = road.tones()
    settle = settle_time(PLANT, model, 1e-4)
    duration = (math.ceil(settle / 2.0) + 1) * 2.0
    run = run_offline(PLANT, road, controller, duration)
    measured = multisine_estimate(run.time_s, run.body_displacement_m, run.wheel_displacement_m,
                                  run.wheel_velocity_mps, run.road_m, PLANT, frequency, 2.0)
    analytic = analytic_transmissibility(PLANT, frequency, model)
    for response in RESPONSES:
        error = np.abs(measured[response] - analytic[response]) / np.abs(analytic[response])
        # what is left is the 1 ms sampling: the first-order hold's sinc^2, 0.2 % at 25 Hz
        assert error.max() < 0.005, (response, error.max())


def test_h1_estimate_of_an_offline_chirp_matches_the_model():
    road = make_road("chirp", start_time=0.0, amplitude=0.01, chirp_start_frequency=0.5,
                        chirp_end_frequency=20.0, chirp_duration=20.0, chirp_method="logarithmic")
    run = run_offline(PLANT, road, PassiveController(), 26.0)
    frequency, measured, coherence = h1_estimate(run.time_s, run.body_displacement_m, run.wheel_displacement_m,
                                                 run.wheel_velocity_mps, run.road_m, PLANT)
    assert coherence is None
    band = (frequency >= 0.5) & (frequency <= 20.0)
    analytic = analytic_transmissibility(PLANT, frequency[band])
    for response in RESPONSES:
        error = np.abs(measured[response][band] - analytic[response]) / np.abs(analytic[response])
        assert error.max() < 0.01, (response, error.max())


def test_settle_time_follows_the_slowest_pole():
    # passive: the body mode, -zeta wn ~ -1.7 1/s, so ln(1e4)/1.7 ~ 5.5 s
    assert settle_time(PLANT, None, 1e-4) == pytest.approx(5.47, abs=0.05)
    unstable = LinearController(pid_controller_tf(2044.0, 29116.0, 500.0, N=100.0))
    assert settle_time(PLANT.replace(suspension_stiffness=1800.0, unsprung_mass=90.0, tire_stiffness=170000.0,
                                     tire_damping=900.0), unstable) == math.inf  # LOOP.md: §4.5 table reading


def test_a_tone_off_the_period_grid_is_refused():
    t = np.arange(2000) * 1e-3
    with pytest.raises(ValueError, match="harmonic of 1/period"):
        multisine_estimate(t, t, t, t, t + 1.0, PLANT, [1.3], 1.0)
