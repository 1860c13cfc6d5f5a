"""The derivative filter and output limit checks, on the CTMS bus suspension example.

Control Tutorials for MATLAB and Simulink, "Suspension: PID controller design": a bus quarter car (m1 2500 kg,
m2 320 kg, k1 80000 N/m, b1 350 N s/m, k2 500000 N/m, b2 15020 N s/m), a PID on x1 - x2 (Kp 1664200,
Ki 1248150, Kd 416050) and a 0.1 m road step; its continuous peak deflection is 5.05 mm at 0.056 s.
"""
import dataclasses

import control as ct
import numpy as np
import pytest

from quartercar_analysis.offline import run_offline
from quartercar_analysis.pid_check import pid_warnings
from quartercar_controller.pid import PidController, PidSettings
from quartercar_plant.model import QuarterCarParameters
from road_profile.roads import make_road

BUS = QuarterCarParameters(sprung_mass=2500.0, unsprung_mass=320.0, suspension_stiffness=80000.0,
                           suspension_damping=350.0, tire_stiffness=500000.0, tire_damping=15020.0)
CTMS_PID = PidSettings(kp=1664200.0, ki=1248150.0, kd=416050.0, measurement="suspension_deflection")
# What the README recommends for a loop this fast at 1 kHz: no filter worth the name, and a limit above the demand.
RECOMMENDED = dataclasses.replace(CTMS_PID, derivative_filter=1.0e6, output_limit=2.0e6)
STEP = 0.1


def _continuous_deflection_response(t):
    """(X1 - X2)/W of the bus with the ideal PID, derived here: A = m1 s^2 + b1 s + k1, B = m2 s^2 + (b1 + b2) s
    + k1 + k2, c = b1 s + k1, D = A B - c^2. Force between the masses: Y = (A + B - 2c)/D F + (c - A)(b2 s + k2)/D W,
    with F = -(kd s^2 + kp s + ki)/s Y, so Y/W = s (c - A)(b2 s + k2) / (s D + (kd s^2 + kp s + ki)(A + B - 2c))."""
    m1, m2, k1, b1, k2, b2 = 2500.0, 320.0, 80000.0, 350.0, 500000.0, 15020.0
    a, b, c = [m1, b1, k1], [m2, b1 + b2, k1 + k2], [0.0, b1, k1]
    d = np.polysub(np.polymul(a, b), np.polymul(c, c))
    force = np.polyadd(np.polysub(a, np.multiply(2, c)), b)
    num = np.polymul([1.0, 0.0], np.polymul(np.polysub(c, a), [b2, k2]))
    den = np.polyadd(np.polymul([1.0, 0.0], d), np.polymul([416050.0, 1664200.0, 1248150.0], force))
    return STEP * ct.step_response(ct.tf(num, den), t).outputs


def test_ctms_continuous_reference_is_5_05_mm_at_0_056_s():
    t = np.linspace(0.0, 1.0, 100_001)
    y = _continuous_deflection_response(t)
    i = int(np.argmax(np.abs(y)))
    assert abs(y[i]) == pytest.approx(5.05e-3, abs=0.01e-3)
    assert t[i] == pytest.approx(0.056, abs=1e-3)


def _peak_deflection(settings, time_step=1e-3):
    road = make_road("step", amplitude=STEP, start_time=0.1)
    run = run_offline(BUS, road, PidController(settings, time_step), 1.0, time_step)
    return float(np.max(np.abs(run.body_displacement_m - run.wheel_displacement_m)))


def test_ctms_bus_at_1_khz_with_the_recommended_filter_is_within_5_percent():
    reference = float(np.max(np.abs(_continuous_deflection_response(np.linspace(0.0, 1.0, 100_001)))))
    assert _peak_deflection(RECOMMENDED) == pytest.approx(reference, rel=0.05)
    # the defaults, N = 100 rad/s and 10 kN, are far off: 14.3 mm filtered, 93 mm saturated
    assert _peak_deflection(dataclasses.replace(CTMS_PID, output_limit=2.0e6)) > 2.5 * reference
    assert _peak_deflection(CTMS_PID) > 15 * reference


def test_the_start_up_check_names_what_dominates_and_is_silent_otherwise():
    lines = pid_warnings(BUS, CTMS_PID, 1e-3, STEP)
    assert len(lines) == 2
    assert lines[0].startswith("derivative_filter 100 rad/s dominates")
    assert lines[1].startswith("output_limit 10000 N dominates") and "1.226e+06 N" in lines[1]
    assert pid_warnings(BUS, RECOMMENDED, 1e-3, STEP) == []
    # the report's controllers on the report's car: neither dominates (peak demand ~900 N)
    for measurement in ("body_displacement", "suspension_deflection"):
        assert pid_warnings(QuarterCarParameters(), PidSettings(measurement=measurement), 1e-3, 0.05) == []


def test_a_run_warns_at_start_up():
    import quartercar

    bus = {**BUS.as_dict(), "kp": 1664200.0, "ki": 1248150.0, "kd": 416050.0,
           "measurement": "suspension_deflection", "amplitude": STEP}
    with pytest.warns(UserWarning) as warned:
        quartercar.simulate(profile="step", controller="pid", duration=0.2, set=bus)
    messages = [str(w.message) for w in warned]
    assert len(messages) == 2
    assert messages[0].startswith("derivative_filter 100 rad/s dominates")
    assert messages[1].startswith("output_limit 10000 N dominates")
