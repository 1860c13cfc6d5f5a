"""Metric definitions on signals with known answers, and the offline loop's physics."""
import numpy as np
import pytest

from quartercar_analysis.metrics import run_metrics, steady_amplitude_ratio, step_metrics
from quartercar_analysis.offline import run_offline
from quartercar_controller.passive import PassiveController, PassiveSettings
from quartercar_controller.pid import PidController, PidSettings
from quartercar_plant.model import QuarterCarParameters
from road_profile.profiles import RoadSettings


def test_step_metrics_of_a_known_second_order_response():
    # x1 = h (1 - e^{-t/tau}) from t = 1 s: rise 10-90 % = tau ln 9, no overshoot.
    t = np.arange(0.0, 20.0, 1e-4)
    tau, h = 0.5, 0.05
    x1 = np.where(t >= 1.0, h * (1 - np.exp(-(t - 1.0) / tau)), 0.0)
    m = step_metrics(t, x1, h, start_time=1.0)
    assert m["rise_time_s"] == pytest.approx(tau * np.log(9), abs=2e-4)
    # |x1 - final| > 2 % h until h e^{-t/tau} = 0.02 h (final is ~h)
    assert m["settling_time_s"] == pytest.approx(tau * np.log(50), abs=2e-3)
    assert m["overshoot_pct"] == pytest.approx(0.0, abs=1e-6)
    assert m["steady_state_error_m"] == pytest.approx(h, rel=1e-9)


def test_rise_time_is_none_when_x1_never_reaches_90_percent():
    t = np.linspace(0, 5, 501)
    m = step_metrics(t, 0.5 * 0.05 * (t > 1), 0.05, 1.0)
    assert m["rise_time_s"] is None


def test_amplitude_ratio_of_a_scaled_sine():
    t = np.arange(0.0, 10.0, 1e-3)
    x3 = 0.05 * np.sin(2 * np.pi * t)
    assert steady_amplitude_ratio(t, 0.3 * x3, x3, 1.0) == pytest.approx(0.3, rel=1e-6)


def test_undefined_metrics_are_none_not_nan():
    m = run_metrics(np.array([]), *(np.array([]),) * 5, QuarterCarParameters(), None)
    assert all(v is None for k, v in m.items()), m


def test_pid_returns_the_body_to_zero_and_passive_follows_the_road():
    params = QuarterCarParameters()
    road = RoadSettings(profile="step", amplitude=0.05, start_time=0.5)
    pid = run_offline(params, road, PidController(PidSettings()), duration=15.0)
    passive = run_offline(params, road, PassiveController(), duration=15.0)
    assert abs(pid.body_displacement_m[-1]) < 1e-4          # integral action: setpoint 0
    assert passive.body_displacement_m[-1] == pytest.approx(0.05, abs=1e-5)


def test_constant_force_passive_ends_offset_by_f_over_ks():
    # The report's "passive with 1500 N": the body settles 1500/ks above the road.
    params = QuarterCarParameters()
    road = RoadSettings(profile="step", amplitude=0.05, start_time=0.5)
    run = run_offline(params, road, PassiveController(PassiveSettings(1500.0)), duration=20.0)
    assert run.body_displacement_m[-1] == pytest.approx(0.05 + 1500.0 / 18000.0, abs=1e-5)


def test_ride_figures_and_validity_flags_on_known_signals():
    params = QuarterCarParameters()
    t = np.arange(0.0, 1.0, 1e-3)
    static = params.static_tire_load_n  # 350 kg * g = 3432.3 N
    assert static == pytest.approx(3432.3275)
    road = np.zeros_like(t)
    wheel = np.full_like(t, 0.01)                   # tire extended 1 cm: kt * 0.01 = 1800 N < static
    body = wheel + 0.02 * np.sin(2 * np.pi * 2 * t)
    accel = np.full_like(t, 2.0)
    m = run_metrics(t, body, wheel, accel, np.zeros_like(t), road, params, None)
    assert m["rms_body_accel_mps2"] == pytest.approx(2.0)
    assert m["rms_suspension_travel_m"] == pytest.approx(0.02 / np.sqrt(2), rel=1e-3)
    assert m["rms_dynamic_tire_load_pct"] == pytest.approx(100 * 1800.0 / static)
    assert m["wheel_lift_off"] is False and m["travel_beyond_limit"] is False and m["linear_model_valid"] is True
    lifted = run_metrics(t, body, wheel * 3, accel, np.zeros_like(t), road, params, None)  # 5400 N > static
    assert lifted["wheel_lift_off"] is True and lifted["linear_model_valid"] is False
    deep = run_metrics(t, body + 0.2, wheel, accel, np.zeros_like(t), road, params, None)
    assert deep["travel_beyond_limit"] is True
