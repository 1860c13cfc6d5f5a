"""Metric definitions on signals with known answers, and the offline loop's physics."""
import numpy as np
import pytest

from quartercar_analysis.metrics import run_metrics, steady_amplitude_ratio, step_metrics
from quartercar_analysis.offline import run_offline
from quartercar_controller.passive import PassiveController, PassiveSettings
from quartercar_controller.pid import PidController, PidSettings
from quartercar_plant.model import QuarterCarParameters
from road_profile.roads import make_road, road_height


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
    road = make_road("step", amplitude=0.05, start_time=0.5)
    pid = run_offline(params, road, PidController(PidSettings()), duration=15.0)
    passive = run_offline(params, road, PassiveController(), duration=15.0)
    assert abs(pid.body_displacement_m[-1]) < 1e-4          # integral action: setpoint 0
    assert passive.body_displacement_m[-1] == pytest.approx(0.05, abs=1e-5)


def test_the_report_pid_holds_the_deflection_at_zero_so_the_body_follows_the_road():
    from quartercar_controller.pid import ReportPidController

    params = QuarterCarParameters()
    road = make_road("step", amplitude=0.05, start_time=0.5)
    preset = ReportPidController().settings
    assert (preset.kp, preset.ki, preset.kd, preset.measurement) == (2044.0, 29116.0, 500.0, "suspension_deflection")
    run = run_offline(params, road, ReportPidController(), duration=15.0)
    deflection = run.body_displacement_m - run.wheel_displacement_m
    assert abs(deflection[-1]) < 1e-5                               # integral action on x1 - x2
    assert run.body_displacement_m[-1] == pytest.approx(0.05, abs=1e-5)  # the body ends on the road


def test_constant_force_passive_ends_offset_by_f_over_ks():
    # The report's "passive with 1500 N": the body settles 1500/ks above the road.
    params = QuarterCarParameters()
    road = make_road("step", amplitude=0.05, start_time=0.5)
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


def test_step_metrics_use_the_plateau_on_ramp_step_ramp():
    """One reference: every figure is read while the road is up, its last x1 the final value."""
    road = make_road("ramp-step-ramp", amplitude=0.075, start_time=0.5, ramp_duration=0.5, hold_duration=2.0)
    plateau_end = road.plateau().end_s
    assert plateau_end == pytest.approx(3.0)
    assert make_road("step").plateau().end_s == float("inf")
    t = np.arange(0.0, 10.0, 1e-3)
    x3 = np.asarray([road_height(road, ti) for ti in t])
    # A body that follows the road exactly: on the plateau it ends at h, so its error is h and it does
    # not overshoot; the road coming down afterwards does not enter any figure.
    follower = step_metrics(t, x3, 0.075, 0.5, plateau_end)
    assert follower["steady_state_error_m"] == pytest.approx(0.075, rel=1e-12)
    assert follower["overshoot_pct"] == pytest.approx(0.0, abs=1e-9)
    assert follower["settling_time_s"] == pytest.approx(0.5 - 0.5 * 0.02, abs=1.1e-3)  # band entered on the ramp
    # A body that rises with the road and decays back to 0 on the plateau, tau = 0.2 s, from t = 1 s:
    # within 2 % h of its final value from about 1 + 0.2 ln 50 = 1.78 s, well before the plateau ends.
    tau = 0.2
    x1 = np.where(t < 1.0, x3, 0.075 * np.exp(-(t - 1.0) / tau))
    decaying = step_metrics(t, x1, 0.075, 0.5, plateau_end)
    assert abs(decaying["steady_state_error_m"]) < 0.075 * np.exp(-2.0 / tau) * 1.01
    final = 0.075 * np.exp(-2.0 / tau)          # x1 as the plateau ends, at 3.0 s
    settled = 1.0 + tau * np.log(0.075 / (0.02 * 0.075 + final))
    assert decaying["settling_time_s"] == pytest.approx(settled - 0.5, abs=1.1e-3)
    # The same decay, 20 times slower, is still moving when the road leaves the plateau: not settled.
    slow = np.where(t < 1.0, x3, 0.075 * np.exp(-(t - 1.0) / (20 * tau)))
    assert step_metrics(t, slow, 0.075, 0.5, plateau_end)["settling_time_s"] is None


def _continuous_passive_tire_unloading(p: QuarterCarParameters, h: float) -> float:
    """-min Ft, Ft = kt (x3 - x2), of the passive car on an ideal road step h, from the transfer function.

    With F = 0: [[A, -c], [-c, B]] [X1, X2] = [0, (ct s + kt) X3], A = Mb s^2 + cs s + ks,
    B = Mu s^2 + (cs + ct) s + ks + kt, c = cs s + ks, so X2/X3 = A (ct s + kt) / (A B - c^2) and
    Ft/X3 = kt (A B - c^2 - A (ct s + kt)) / (A B - c^2). Written out here, stepped by scipy.signal."""
    from scipy import signal

    a = [p.sprung_mass, p.suspension_damping, p.suspension_stiffness]
    b = [p.unsprung_mass, p.suspension_damping + p.tire_damping, p.suspension_stiffness + p.tire_stiffness]
    c = [p.suspension_damping, p.suspension_stiffness]
    den = np.polysub(np.polymul(a, b), np.polymul(c, c))
    num = p.tire_stiffness * np.polysub(den, np.polymul(a, [p.tire_damping, p.tire_stiffness]))
    t = np.linspace(0.0, 2.0, 400_001)
    _, ft = signal.step(signal.lti(num, den), T=t)
    return -h * float(ft.min())


@pytest.mark.parametrize("controller", ["passive", "lqr"])
def test_peak_tire_unloading_does_not_depend_on_dt_on_the_step(controller):
    from quartercar_controller.interface import host

    params = QuarterCarParameters()
    road = make_road("step", amplitude=0.05, start_time=0.5)
    peaks, jumps = [], []
    for dt in (1e-3, 1e-4):
        run = run_offline(params, road, host(controller, {}, dt), duration=2.0, time_step=dt)
        m = run_metrics(run.time_s, run.body_displacement_m, run.wheel_displacement_m, run.body_acceleration_mps2,
                        run.force_n, run.road_m, params, road)
        peaks.append(m["peak_tire_unloading_n"])
        jumps.append(m["max_dynamic_tire_force_n"])
    assert peaks[0] == pytest.approx(peaks[1], rel=2e-3)
    assert abs(jumps[0] / jumps[1] - 1) > 5e-3    # the sample at the jump is dt's: 8924 N against 8993 N
    if controller == "passive":
        assert peaks[1] == pytest.approx(_continuous_passive_tire_unloading(params, 0.05), rel=2e-3)
