"""Roads for frequency response: a swept sine (chirp) and a periodic multisine (no ROS imports).

chirp: amplitude sin(theta(t)) with the instantaneous frequency swept from chirp_start_frequency to
chirp_end_frequency over chirp_duration (scipy.signal.chirp, linear or logarithmic), 0 afterwards.
It starts at 0 with zero phase, so the road does not jump at start_time.

multisine: a sum of equal-amplitude sines whose frequencies are whole multiples of 1/multisine_period,
with Schroeder's phases (low crest factor). Every tone completes a whole number of cycles in each
period, so the DFT of one steady-state period has each tone in its own bin: no leakage, an exact
frequency response at every tone. The sum is scaled so that its peak is `amplitude`, as for the
other profiles. Tones: multisine_tones log-spaced between multisine_min_frequency and
multisine_max_frequency (rounded to harmonics, duplicates merged), or an explicit comma-separated
multisine_frequencies list (each a harmonic of 1/multisine_period).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from quartercar_common.settings import POSITIVE, Settings, setting
from road_profile.profiles import Shaped, amplitude, start_time
from road_profile.roads import ProfileError

# scipy.signal and scipy.optimize are imported where they are used: their import is slow, and every road
# node (a step road too) would otherwise pay for it at start-up.

CHIRP_METHODS = ("linear", "logarithmic")
# A frequency given in multisine_frequencies may be this far (relative) from a harmonic of 1/period.
HARMONIC_TOLERANCE = 1e-6


@dataclass(frozen=True)
class ChirpParameters(Settings):
    error = ProfileError
    amplitude: float = amplitude(0.01, "the sweep's peak")
    start_time: float = start_time()
    chirp_start_frequency: float = setting(0.5, "Hz", "first frequency", **POSITIVE)
    chirp_end_frequency: float = setting(20.0, "Hz", "last frequency", **POSITIVE)
    chirp_duration: float = setting(20.0, "s", "the sweep's length; 0 after it", **POSITIVE)
    chirp_method: str = setting("linear", "", "how the frequency sweeps (scipy.signal.chirp)", choices=CHIRP_METHODS)


class Chirp(Shaped):
    """A swept sine, amplitude sin(theta(t)), from chirp_start_frequency to chirp_end_frequency."""

    Parameters = ChirpParameters

    def shape(self, t):
        p = self.parameters
        return chirp_height(t, p.amplitude, p.chirp_start_frequency, p.chirp_end_frequency, p.chirp_duration,
                            p.chirp_method)


@dataclass(frozen=True)
class MultisineParameters(Settings):
    error = ProfileError
    amplitude: float = amplitude(0.01, "the sum's peak")
    start_time: float = start_time()
    multisine_period: float = setting(4.0, "s", "every tone is a whole multiple of 1/period", **POSITIVE)
    multisine_min_frequency: float = setting(0.25, "Hz", "lowest tone", **POSITIVE)
    multisine_max_frequency: float = setting(25.0, "Hz", "highest tone", **POSITIVE)
    multisine_tones: int = setting(30, "", "log-spaced tones between min and max (fewer once rounded to "
                                   "harmonics)", minimum=1)
    multisine_frequencies: str = setting("", "Hz", "comma-separated; overrides min/max/tones when set")

    def __post_init__(self):
        super().__post_init__()
        try:
            self.harmonics()
        except ValueError as error:
            raise ProfileError(str(error)) from None

    def harmonics(self) -> tuple[int, ...]:
        return multisine_harmonics(self.multisine_period, self.multisine_min_frequency, self.multisine_max_frequency,
                                   self.multisine_tones, self.multisine_frequencies)


class Multisine(Shaped):
    """Equal sines at harmonics of 1/multisine_period with Schroeder's phases, scaled to peak at amplitude."""

    Parameters = MultisineParameters

    def shape(self, t):
        return multisine_height(t, self.parameters)

    def tones(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(frequencies Hz, amplitudes m, phases rad): height = sum a sin(2 pi f (t - start_time) + phi)."""
        return multisine_tones(self.parameters)


def chirp_height(t: np.ndarray, amplitude: float, start_frequency: float, end_frequency: float,
                 duration: float, method: str) -> np.ndarray:
    """amplitude sin(theta(t)) for 0 <= t <= duration, else 0 (t measured from the profile's start)."""
    import scipy.signal  # noqa: PLC0415 - see the imports

    inside = (t >= 0.0) & (t <= duration)
    # phi=-90: scipy's cosine becomes a sine, 0 at t = 0
    wave = scipy.signal.chirp(np.clip(t, 0.0, duration), start_frequency, duration, end_frequency,
                              method=method, phi=-90.0)
    return np.where(inside, amplitude * wave, 0.0)


@functools.lru_cache(maxsize=32)  # the road node asks once per step
def multisine_harmonics(period: float, min_frequency: float, max_frequency: float, tones: int,
                        frequencies: str = "") -> tuple[int, ...]:
    """The tones as harmonic numbers k (frequency k / period), increasing and distinct."""
    if frequencies.strip():
        try:
            values = [float(item) for item in frequencies.split(",") if item.strip()]
        except ValueError:
            raise ValueError(f"multisine_frequencies must be comma-separated numbers in Hz, "
                             f"got {frequencies!r}") from None
        harmonics = []
        for value in values:
            k = round(value * period)
            if not math.isfinite(value) or k < 1 or abs(value * period - k) > HARMONIC_TOLERANCE * max(k, 1):
                raise ValueError(f"multisine_frequencies: {value} Hz is not a whole multiple of "
                                 f"1/multisine_period = {1.0 / period:g} Hz")
            harmonics.append(k)
        return tuple(sorted(set(harmonics)))
    if max_frequency < min_frequency:
        raise ValueError(f"multisine_max_frequency ({max_frequency}) must be >= multisine_min_frequency "
                         f"({min_frequency})")
    lowest, highest = round(min_frequency * period), round(max_frequency * period)
    if lowest < 1:
        raise ValueError(f"multisine_min_frequency must be >= 1/multisine_period = {1.0 / period:g} Hz "
                         f"(the lowest tone the period holds), got {min_frequency}")
    grid = np.geomspace(lowest, highest, tones) if tones > 1 else np.array([lowest])
    return tuple(sorted(set(int(k) for k in np.round(grid))))


def schroeder_phases(count: int) -> np.ndarray:
    """Schroeder's phases for `count` equal-power tones: phi_k = -pi k (k - 1) / count, k = 1..count."""
    k = np.arange(1, count + 1)
    return -math.pi * k * (k - 1) / count


@functools.lru_cache(maxsize=32)
def _unit_multisine(period: float, harmonics: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray, float]:
    """(frequencies Hz, phases, per-tone amplitude) of the multisine whose peak over a period is 1."""
    frequencies = np.asarray(harmonics, dtype=float) / period
    phases = schroeder_phases(len(harmonics))

    def wave(t):
        return np.sum(np.sin(2.0 * math.pi * np.multiply.outer(np.atleast_1d(t), frequencies) + phases), axis=-1)

    # Peak of |wave| over one period: a dense grid, then each of the highest grid maxima refined
    # (the value at a refined maximum is exact to rounding, so the scaled peak is `amplitude`).
    samples = max(4096, 32 * harmonics[-1])
    grid = np.arange(samples) * (period / samples)
    values = np.abs(wave(grid))
    step = period / samples
    peak = float(values.max())
    import scipy.optimize  # noqa: PLC0415 - see the imports
    for i in np.argsort(values)[-8:]:
        found = scipy.optimize.minimize_scalar(lambda x: -abs(float(wave(x)[0])), method="bounded",
                                               bounds=(grid[i] - step, grid[i] + step),
                                               options={"xatol": 1e-13 * period})
        peak = max(peak, -float(found.fun))
    return frequencies, phases, 1.0 / peak


def multisine_tones(parameters: MultisineParameters) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(frequencies Hz, amplitudes m, phases rad) of a multisine road: height = sum a sin(2 pi f t + phi)."""
    frequencies, phases, unit = _unit_multisine(parameters.multisine_period, parameters.harmonics())
    return frequencies.copy(), np.full(frequencies.size, parameters.amplitude * unit), phases.copy()


def multisine_height(t: np.ndarray, parameters: MultisineParameters) -> np.ndarray:
    frequencies, amplitudes, phases = multisine_tones(parameters)
    wave = np.sin(2.0 * math.pi * np.multiply.outer(t, frequencies) + phases) @ amplitudes
    return np.where(t >= 0.0, wave, 0.0)
