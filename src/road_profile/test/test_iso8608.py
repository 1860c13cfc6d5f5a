"""ISO 8608 roads: class table, PSD of a generated road against Gd(n), seeds, the time mapping."""
import numpy as np
import pytest
from scipy.signal import welch

from road_profile.iso8608 import BAND, Iso8608Road, band_variance, class_gd_n0, class_limits, classify, displacement_psd
from road_profile.roads import ProfileError, make_road, road_height

# ISO 8608 Table (degree of roughness, Gd(n0) in 1e-6 m^3 at n0 = 0.1 cycles/m): lower limit, geometric mean,
# upper limit. A has no lower limit, H no upper one.
ISO8608_TABLE = {"A": (0, 16, 32), "B": (32, 64, 128), "C": (128, 256, 512), "D": (512, 1024, 2048),
                 "E": (2048, 4096, 8192), "F": (8192, 16384, 32768), "G": (32768, 65536, 131072),
                 "H": (131072, 262144, np.inf)}


@pytest.mark.parametrize("road_class", list(ISO8608_TABLE))
def test_class_means_and_limits_are_the_standards(road_class):
    lower, mean, upper = ISO8608_TABLE[road_class]
    assert class_gd_n0(road_class) == pytest.approx(mean * 1e-6, rel=1e-12)
    assert class_limits(road_class) == pytest.approx((lower * 1e-6, upper * 1e-6), rel=1e-12)
    assert classify(mean * 1e-6) == road_class
    if lower:
        assert classify(lower * 1e-6 * 1.0001) == road_class
        assert classify(lower * 1e-6 * 0.9999) != road_class
    if np.isfinite(upper):
        assert classify(upper * 1e-6 * 0.9999) == road_class


def test_psd_follows_the_waviness_two():
    # Gd(n) = Gd(n0) (n/n0)^-2: ten times the frequency, a hundredth of the density.
    assert displacement_psd(0.1, "C") == pytest.approx(256e-6)
    assert displacement_psd(1.0, "C") == pytest.approx(2.56e-6)
    assert displacement_psd(0.01, "C") == pytest.approx(25600e-6)


# Octave bands from 1/64 cycles/m to the band's top (2.83). The half octave above 0.011 is left out: there
# Gd(n) is largest and starts abruptly, and Welch's window leaks part of it below 0.011.
OCTAVES = [2.0 ** k for k in range(-6, 2)] + [BAND[1]]


def octave_power_errors(road_class, seed):
    """Per octave band: (power of the generated road's Welch PSD) / (integral of Gd(n)) - 1, and the
    Gd(n0) fitted from the power between 1/32 and 2 cycles/m."""
    road = Iso8608Road(road_class, seed)
    spacing = 0.1                                  # m: Nyquist 5 cycles/m, above the band's 2.83
    heights = road.height(np.arange(0.0, 10_000.0, spacing))   # 10 km
    n, psd = welch(heights, fs=1.0 / spacing, nperseg=8192)     # 819 m segments: 0.0012 cycles/m bins
    dn = n[1] - n[0]
    errors = []
    for low, high in zip(OCTAVES[:-1], OCTAVES[1:]):
        inside = (n >= low) & (n < high)
        errors.append(psd[inside].sum() * dn / band_variance(low, high, road_class) - 1.0)
    inside = (n >= 1 / 32) & (n < 2.0)
    fitted = psd[inside].sum() * dn / band_variance(1 / 32, 2.0, road_class) * class_gd_n0(road_class)
    return np.array(errors), fitted


@pytest.mark.parametrize("road_class,seed", [("B", 1), ("D", 7)])
def test_generated_psd_matches_the_class_within_10_percent_per_octave(road_class, seed):
    errors, fitted_gd_n0 = octave_power_errors(road_class, seed)
    assert np.all(np.abs(errors) < 0.10), np.round(errors * 100, 1)
    assert fitted_gd_n0 == pytest.approx(class_gd_n0(road_class), rel=0.05)
    assert classify(fitted_gd_n0) == road_class


def test_rms_is_the_integral_of_gd_over_the_band():
    road = Iso8608Road("C", 0)
    # 256e-6 * 0.01 * (1/0.011 - 1/2.83) = 2.3185e-4 m^2 -> 15.2 mm
    assert road.rms_m == pytest.approx(np.sqrt(256e-6 * 0.01 * (1 / 0.011 - 1 / 2.83)), rel=1e-9)
    assert road.rms_m == pytest.approx(0.015227, rel=1e-4)
    heights = road.height(np.arange(0.0, 10_000.0, 0.5))   # 2 % off for this seed: 10 km is 110 longest waves
    assert np.std(heights) == pytest.approx(road.rms_m, rel=0.05)


def test_a_seed_is_reproducible_and_seeds_differ():
    x = np.linspace(0.0, 500.0, 5001)
    first = Iso8608Road("C", 3).height(x)
    np.testing.assert_array_equal(first, Iso8608Road("C", 3).height(x))
    other = Iso8608Road("C", 4).height(x)
    assert np.corrcoef(first, other)[0, 1] < 0.5
    assert np.max(np.abs(first - other)) > 0.01


def test_the_road_in_time_is_the_road_in_space_at_the_vehicle_speed():
    settings = make_road("iso8608", road_class="E", seed=5, vehicle_speed=20.0, start_time=0.5)
    road = Iso8608Road("E", 5)
    t = np.arange(0.0, 3.0, 1e-3)
    expected = np.where(t >= 0.5, road.height(20.0 * np.maximum(t - 0.5, 0.0)) - road.height(0.0), 0.0)
    np.testing.assert_allclose(road_height(settings, t), expected, rtol=0, atol=1e-15)
    assert road_height(settings, 0.5) == pytest.approx(0.0, abs=1e-15)  # starts at 0: no step
    assert road_height(settings, 1.234) == pytest.approx(expected[1234], abs=1e-15)  # one sample = the array


@pytest.mark.parametrize("kwargs,message", [
    ({"road_class": "J"}, "road_class must be one of A, B, C, D, E, F, G, H, got 'J'"),
    ({"road_class": "AB"}, "road_class must be one of"),
    ({"seed": -1}, "seed must be an integer >= 0, got -1"),
    ({"seed": 1.5}, "seed must be an integer >= 0"),
    ({"vehicle_speed": 0.0}, "vehicle_speed must be > 0"),
])
def test_bad_iso8608_settings_are_refused(kwargs, message):
    with pytest.raises(ProfileError, match=message):
        make_road("iso8608", **kwargs)


def test_lower_case_class_is_accepted():
    assert make_road("iso8608", road_class="d").parameters.road_class == "D"
