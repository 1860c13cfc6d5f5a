"""Chirp and multisine roads against their closed-form definitions."""
import math

import numpy as np
import pytest

from road_profile.roads import ProfileError, make_road, road_height


def test_linear_chirp_follows_its_phase_law_and_stops_after_its_duration():
    road = make_road("chirp", amplitude=0.02, start_time=1.0, chirp_start_frequency=1.0,
                        chirp_end_frequency=11.0, chirp_duration=5.0)
    t = np.linspace(0.0, 5.0, 2001)
    # theta = 2 pi (f0 t + (f1 - f0) t^2 / (2 T)): instantaneous frequency f0 + (f1 - f0) t / T
    expected = 0.02 * np.sin(2 * math.pi * (1.0 * t + 10.0 * t ** 2 / 10.0))
    np.testing.assert_allclose(road_height(road, 1.0 + t), expected, atol=1e-12)
    assert road_height(road, 0.999) == 0.0 and road_height(road, 6.001) == 0.0
    assert road_height(road, 1.0) == pytest.approx(0.0, abs=1e-15)  # no jump at the start


def test_logarithmic_chirp_follows_its_phase_law():
    road = make_road("chirp", amplitude=0.01, start_time=0.0, chirp_start_frequency=0.5,
                        chirp_end_frequency=20.0, chirp_duration=8.0, chirp_method="logarithmic")
    t = np.linspace(0.0, 8.0, 4001)
    rate = math.log(20.0 / 0.5) / 8.0  # f(t) = f0 exp(rate t)
    expected = 0.01 * np.sin(2 * math.pi * 0.5 * (np.exp(rate * t) - 1.0) / rate)
    np.testing.assert_allclose(road_height(road, t), expected, atol=1e-10)


def test_multisine_has_equal_tones_in_their_own_bins_and_its_peak_is_the_amplitude():
    road = make_road("multisine", amplitude=0.01, start_time=0.0, multisine_period=2.0,
                        multisine_min_frequency=0.5, multisine_max_frequency=20.0, multisine_tones=12)
    samples = 2000
    t = np.arange(samples) * (2.0 / samples)
    spectrum = np.fft.rfft(road_height(road, t)) * 2.0 / samples
    harmonics = np.flatnonzero(np.abs(spectrum) > 1e-9)
    assert list(harmonics) == sorted({int(k) for k in np.round(np.geomspace(1, 40, 12))})
    amplitudes = np.abs(spectrum[harmonics])
    np.testing.assert_allclose(amplitudes, amplitudes[0], rtol=1e-9)
    # Schroeder: phase of tone k (1-based) is -pi k (k-1) / N; sin(x + phi) has DFT phase phi - pi/2
    n = harmonics.size
    k = np.arange(1, n + 1)
    phase_error = np.angle(spectrum[harmonics] * np.exp(-1j * (-math.pi * k * (k - 1) / n - math.pi / 2)))
    np.testing.assert_allclose(phase_error, 0.0, atol=1e-8)
    dense = road_height(road, np.linspace(0.0, 2.0, 400_001))
    assert np.max(np.abs(dense)) == pytest.approx(0.01, rel=1e-6)
    assert np.max(np.abs(dense)) <= 0.01 + 1e-15
    # Schroeder phases keep the crest factor well below that of aligned phases (sqrt(2 n) = 4.9 here;
    # 2.79 for these log-spaced tones)
    crest = np.max(np.abs(dense)) / np.sqrt(np.mean(dense ** 2))
    assert crest < 0.6 * math.sqrt(2 * n)


def test_multisine_is_periodic_and_explicit_frequencies_are_used():
    road = make_road("multisine", start_time=0.5, multisine_period=1.0,
                        multisine_frequencies="3, 1, 7")
    t = np.linspace(0.5, 1.5, 101)
    np.testing.assert_allclose(road_height(road, t), road_height(road, t + 3.0), atol=1e-12)
    spectrum = np.abs(np.fft.rfft(road_height(road, 0.5 + np.arange(1000) * 1e-3)))
    assert list(np.flatnonzero(spectrum > 1e-9 * spectrum.max())) == [1, 3, 7]


@pytest.mark.parametrize("kwargs,message", [
    ({"profile": "chirp", "chirp_method": "quadratic"}, "chirp_method must be one of linear, logarithmic"),
    ({"profile": "chirp", "chirp_duration": 0.0}, "chirp_duration must be > 0, got 0.0"),
    ({"profile": "chirp", "chirp_end_frequency": float("inf")}, "chirp_end_frequency must be finite, got inf"),
    ({"profile": "multisine", "multisine_period": 2.0, "multisine_min_frequency": 0.2},
     r"multisine_min_frequency must be >= 1/multisine_period = 0.5 Hz"),
    ({"profile": "multisine", "multisine_min_frequency": 5.0, "multisine_max_frequency": 1.0},
     r"multisine_max_frequency \(1.0\) must be >= multisine_min_frequency"),
    ({"profile": "multisine", "multisine_period": 1.0, "multisine_frequencies": "1,2.5"},
     r"2.5 Hz is not a whole multiple of 1/multisine_period = 1 Hz"),
    ({"profile": "multisine", "multisine_frequencies": "1,two"}, "comma-separated numbers"),
    ({"profile": "multisine", "multisine_tones": 0}, "multisine_tones must be an integer >= 1"),
])
def test_bad_sweep_settings_are_refused_in_one_line(kwargs, message):
    with pytest.raises(ProfileError, match=message):
        make_road(**kwargs)
