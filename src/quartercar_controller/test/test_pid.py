"""The discrete PID against a continuous closed loop, anti-windup and validation."""
import numpy as np
import pytest
import scipy.signal

from quartercar_controller.interface import State
from quartercar_controller.passive import PassiveController, PassiveSettings
from quartercar_controller.pid import GainError, PidController, PidSettings


def closed_loop_discrete(settings, dt, t_end, tau=2.0):
    """Slow first-order plant tau y' = -y + u, exactly discretized (ZOH), under the discrete PID."""
    phi = np.exp(-dt / tau)
    gamma = 1.0 - phi
    pid = PidController(settings, dt)
    y, ys = 0.0, []
    for _ in range(int(round(t_end / dt))):
        ys.append(y)
        u = pid.update(y)
        y = phi * y + gamma * u
    return np.array(ys)


def closed_loop_continuous(kp, ki, kd, n, t, tau=2.0):
    """Continuous PID, G = 1/(tau s + 1), via polynomials over the common denominator s (s + n).

    The discrete PID starts without a derivative kick, so after t = 0 it differentiates
    only the plant's motion: the reference therefore applies D = kd n s/(s+n) to -y.
    """
    pi_num = np.polymul([kp, ki], [1.0, n])          # (kp s + ki)(s + n)
    d_num = [kd * n, 0.0, 0.0]                        # kd n s^2
    plant_den = np.polymul([tau, 1.0], np.polymul([1.0, 0.0], [1.0, n]))
    den = np.polyadd(np.polyadd(plant_den, pi_num), d_num)
    _, y = scipy.signal.step((pi_num, den), T=t)
    return y


@pytest.mark.parametrize("kp,ki,kd", [(2.0, 1.0, 0.0), (2.0, 1.0, 0.5), (5.0, 0.0, 0.2)])
def test_discrete_pid_tracks_the_continuous_closed_loop(kp, ki, kd):
    dt, t_end, n = 1e-3, 10.0, 50.0
    settings = PidSettings(kp=kp, ki=ki, kd=kd, derivative_filter=n, setpoint=1.0, output_limit=1e6)
    ours = closed_loop_discrete(settings, dt, t_end)
    t = np.arange(len(ours)) * dt
    reference = closed_loop_continuous(kp, ki, kd, n, t)
    # backward-Euler PID on a 1 ms grid: O(dt) difference on a response of size 1
    assert np.max(np.abs(ours - reference)) < 5e-3
    assert ours[-1] == pytest.approx(reference[-1], abs=1e-3)


def test_error_sign_is_negative_feedback_on_body_displacement():
    pid = PidController(PidSettings(kp=2044.0, ki=0.0, kd=0.0))
    assert pid.update(0.01) == pytest.approx(-20.44)  # body up -> push it down


def test_suspension_deflection_measurement():
    pid = PidController(PidSettings(kp=100.0, ki=0.0, kd=0.0, measurement="suspension_deflection"))
    assert pid.update(0.03, 0.01) == pytest.approx(-2.0)


def test_clamping_holds_the_integrator_in_saturation():
    settings = PidSettings(kp=0.0, ki=1000.0, kd=0.0, output_limit=10.0, setpoint=1.0)
    pid = PidController(settings, 1e-3)
    outputs = [pid.update(0.0) for _ in range(1000)]
    assert max(outputs) == 10.0
    assert pid.integral <= 10.0 + 1.0  # stopped near the limit instead of growing to 1000
    naive = PidController(settings.replace(anti_windup="none"), 1e-3)
    for _ in range(1000):
        naive.update(0.0)
    assert naive.integral == pytest.approx(1000.0, rel=1e-3)


def test_back_calculation_bleeds_the_integrator():
    settings = PidSettings(kp=0.0, ki=1000.0, kd=0.0, output_limit=10.0, setpoint=1.0,
                           anti_windup="back_calculation", back_calculation_gain=50.0)
    pid = PidController(settings, 1e-3)
    for _ in range(5000):
        pid.update(0.0)
    # discrete equilibrium of I += (ki e + kb (u - I - ki e dt)) dt: I = u + ki e (1/kb - dt)
    assert pid.integral == pytest.approx(10.0 + 1000.0 * (1 / 50.0 - 1e-3), rel=1e-9)


def test_follow_on_standby_makes_the_next_output_continue_the_applied_force():
    pid = PidController(PidSettings(kp=2044.0, ki=29116.0, kd=500.0))
    assert pid.follow(applied_force=750.0, body_displacement=0.01) == 750.0
    first = pid.update(0.01)
    assert first == pytest.approx(750.0 + 29116.0 * -0.01 * 1e-3, abs=1e-6)


def test_passive_constant_force():
    assert PassiveController().command(State(0.0, 0.1, 0.0)) == 0.0
    assert PassiveController(PassiveSettings(1500.0)).command(State(0.0, 0.1, 0.0)) == 1500.0
    with pytest.raises(ValueError, match="constant_force must be a finite number, got nan"):
        PassiveSettings(float("nan"))


@pytest.mark.parametrize("changes,message", [
    ({"kp": -1.0}, "kp must be a finite number >= 0 N/m, got -1.0"),
    ({"ki": float("nan")}, r"ki must be a finite number >= 0 N/\(m s\), got nan"),
    ({"kd": "fast"}, "kd must be a finite number >= 0 N s/m, got 'fast'"),
    ({"output_limit": 0.0}, "output_limit must be > 0"),
    ({"measurement": "wheel"}, "measurement must be one of"),
    ({"anti_windup": "magic"}, "anti_windup must be one of"),
])
def test_invalid_settings_are_refused_with_their_reason(changes, message):
    with pytest.raises(GainError, match=message):
        PidSettings().replace(**changes)
