"""ISO 2631-1 Wk weighting against the standard's table, VDV of a sine, Annex C comfort ranges, tire load."""
import math

import numpy as np
import pytest
from scipy import signal

from quartercar_analysis.comfort import (
    comfort_metrics,
    comfort_reactions,
    rms,
    vibration_dose_value,
    wk_analog_gain,
    wk_sos,
    wk_weighted,
)
from quartercar_analysis.metrics import run_metrics
from quartercar_plant.model import QuarterCarParameters

# ISO 2631-1:1997 Table 3, Wk column (factor x 1000) at the nominal one-third-octave frequencies 0.5-80 Hz.
# Transcribed from public copies of the table; our Annex A formula reproduces every entry within 0.3 %,
# which the two sources (table and ISO 8041's filter parameters) could not do by accident.
TABLE3_HZ = [0.5, 0.63, 0.8, 1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8, 10, 12.5, 16, 20, 25, 31.5, 40, 50, 63, 80]
TABLE3_WK = [418, 459, 477, 482, 484, 494, 531, 631, 804, 967, 1039, 1054, 1036, 988, 902, 768, 636, 513, 405,
             314, 246, 186, 132]


def test_analog_wk_matches_the_standards_table():
    gain = wk_analog_gain(TABLE3_HZ) * 1000.0
    np.testing.assert_allclose(gain, TABLE3_WK, rtol=0.005)   # the table rounds to 3 digits: 0.4 % at 0.132
    assert wk_analog_gain(1.0) == pytest.approx(0.482, abs=0.001)
    assert wk_analog_gain(4.0) == pytest.approx(0.967, abs=0.001)
    assert wk_analog_gain(8.0) == pytest.approx(1.036, abs=0.001)
    assert wk_analog_gain(16.0) == pytest.approx(0.768, abs=0.001)


def test_digital_wk_at_1_khz_follows_the_table():
    frequency, response = signal.sosfreqz(wk_sos(1000.0), worN=np.array(TABLE3_HZ), fs=1000.0)
    gain = np.abs(response) * 1000.0
    low = frequency <= 31.5   # the bilinear map compresses frequencies towards Nyquist: 1.4 % at 80 Hz
    np.testing.assert_allclose(gain[low], np.array(TABLE3_WK)[low], rtol=0.005)
    np.testing.assert_allclose(gain[~low], np.array(TABLE3_WK)[~low], rtol=0.02)


def test_vdv_of_a_sine_is_the_analytic_value():
    # VDV of A sin(2 pi f t) over whole periods: A (3T/8)^(1/4), since the mean of sin^4 is 3/8.
    t = np.arange(0.0, 20.0, 1e-3)
    a = 1.5 * np.sin(2 * np.pi * 2.0 * t)
    assert vibration_dose_value(a, 1000.0) == pytest.approx(1.5 * (3 * 20.0 / 8) ** 0.25, rel=1e-9)


def test_weighted_rms_and_vdv_of_a_4_hz_sine_carry_the_wk_gain():
    t = np.arange(0.0, 60.0, 1e-3)
    amplitude = 1.0
    m = comfort_metrics(t, amplitude * np.sin(2 * np.pi * 4.0 * t))
    # |Wk(4 Hz)| = 0.967 (Table 3); the filter's start from rest costs under 0.1 % over 60 s.
    assert m["weighted_rms_body_accel_mps2"] == pytest.approx(0.967 * amplitude / math.sqrt(2), rel=2e-3)
    assert m["vdv_body_accel_mps1_75"] == pytest.approx(0.967 * amplitude * (3 * 60.0 / 8) ** 0.25, rel=2e-3)
    assert m["comfort_reaction"] == "fairly uncomfortable"        # 0.684 m/s^2


def test_weighting_removes_what_the_band_limits_exclude():
    t = np.arange(0.0, 60.0, 1e-3)
    constant = wk_weighted(np.full(t.size, 9.81), 1000.0)   # gravity left in: the 0.4 Hz high-pass removes it
    assert rms(constant[-10_000:]) < 1e-3


@pytest.mark.parametrize("a_w,expected", [
    (0.2, ("not uncomfortable",)),
    (0.315, ("a little uncomfortable",)),
    (0.55, ("a little uncomfortable", "fairly uncomfortable")),
    (0.7, ("fairly uncomfortable",)),
    (0.9, ("fairly uncomfortable", "uncomfortable")),
    (1.0, ("uncomfortable",)),
    (1.3, ("uncomfortable", "very uncomfortable")),
    (2.2, ("very uncomfortable", "extremely uncomfortable")),
    (3.0, ("extremely uncomfortable",)),
])
def test_annex_c_ranges_overlap_and_every_matching_one_is_reported(a_w, expected):
    assert comfort_reactions(a_w) == expected


def test_comfort_metrics_are_none_without_acceleration():
    t = np.arange(0.0, 1.0, 1e-3)
    assert set(comfort_metrics(t, np.full(t.size, np.nan)).values()) == {None}
    assert set(comfort_metrics(t[:1], t[:1]).values()) == {None}


def test_run_metrics_carry_comfort_and_relative_tire_load():
    params = QuarterCarParameters()
    static = 350.0 * 9.80665                    # (Mb + Mu) g of Table 1: 3432.3 N
    t = np.arange(0.0, 2.0, 1e-3)
    wheel = 0.01 * np.sin(2 * np.pi * 5.0 * t)  # kt = 180000 N/m: a tire force of 1800 N amplitude
    body = wheel + 0.02
    accel = np.sin(2 * np.pi * 8.0 * t)
    m = run_metrics(t, body, wheel, accel, np.zeros_like(t), np.zeros_like(t), params, None)
    assert m["max_dynamic_tire_load_pct"] == pytest.approx(100 * 1800.0 / static, rel=1e-6)          # 52.44 %
    assert m["rms_dynamic_tire_load_pct"] == pytest.approx(100 * 1800.0 / math.sqrt(2) / static, rel=1e-6)
    assert m["rms_suspension_travel_m"] == pytest.approx(0.02)
    assert m["weighted_rms_body_accel_mps2"] == pytest.approx(1.036 / math.sqrt(2), rel=0.01)  # Wk(8 Hz) = 1.036
    assert m["comfort_reaction"] == "fairly uncomfortable"
