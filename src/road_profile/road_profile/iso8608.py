"""ISO 8608 random road profiles (no ROS imports).

ISO 8608 classifies a road by its displacement PSD over the spatial frequency n (cycles/m):
Gd(n) = Gd(n0) (n / n0)^-w, n0 = 0.1 cycles/m, waviness w = 2. Class A has Gd(n0) = 16e-6 m^3
(the class's geometric mean) and each class after it four times more, up to H; a class spans a
factor 2 either side of its mean (A has no lower limit, H no upper one).

A profile is synthesized as a sum of cosines with random phases (harmonic superposition):
z(x) = sum_i A_i cos(2 pi n_i x + phi_i) over BAND, the standard's range 0.011-2.83 cycles/m
(wavelengths 0.35-91 m). The band is cut into COMPONENTS log-spaced bins; each cosine carries its
bin's exact variance A_i^2 / 2 = integral of Gd over the bin, and sits at a random frequency
inside it, so the sum has no period. Everything random comes from numpy's Generator seeded with
`seed`: the same (class, seed) is the same road on every run and machine.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from quartercar_common.settings import POSITIVE, Settings, setting
from road_profile.roads import ProfileError

CLASSES = "ABCDEFGH"
REFERENCE_SPATIAL_FREQUENCY = 0.1      # n0, cycles/m
WAVINESS = 2.0                         # w
CLASS_A_GD_N0 = 16e-6                  # m^3, Gd(n0) of class A; x4 per class
BAND = (0.011, 2.83)                   # cycles/m, ISO 8608's spatial frequency range
COMPONENTS = 1000                      # cosines, log-spaced over BAND
_CHUNK = 2048                          # samples evaluated at once (bounds the temporary matrix)


def class_index(road_class: str) -> int:
    if not isinstance(road_class, str) or len(road_class) != 1 or road_class.upper() not in CLASSES:
        raise ValueError(f"road_class must be one of {', '.join(CLASSES)}, got {road_class!r}")
    return CLASSES.index(road_class.upper())


def class_gd_n0(road_class: str) -> float:
    """Gd(n0) in m^3: the class's geometric mean (A 16e-6 ... H 262144e-6)."""
    return CLASS_A_GD_N0 * 4.0 ** class_index(road_class)


def class_limits(road_class: str) -> tuple[float, float]:
    """(lower, upper) Gd(n0) in m^3 of the class: half and twice its mean; A from 0, H to infinity."""
    index, mean = class_index(road_class), class_gd_n0(road_class)
    return (0.0 if index == 0 else mean / 2.0, math.inf if index == len(CLASSES) - 1 else mean * 2.0)


def classify(gd_n0: float) -> str:
    """The class whose limits hold Gd(n0) (a limit belongs to the upper class)."""
    for road_class in CLASSES:
        if gd_n0 < class_limits(road_class)[1]:
            return road_class
    return CLASSES[-1]


def displacement_psd(spatial_frequency, road_class: str):
    """Gd(n) in m^3 (m^2 per cycle/m) at n cycles/m."""
    n = np.asarray(spatial_frequency, dtype=float)
    return class_gd_n0(road_class) * (n / REFERENCE_SPATIAL_FREQUENCY) ** -WAVINESS


def band_variance(low: float, high: float, road_class: str) -> float:
    """Integral of Gd(n) from low to high (w = 2): the variance in m^2 of the road's heights in that band."""
    n0 = REFERENCE_SPATIAL_FREQUENCY
    return class_gd_n0(road_class) * n0 ** 2 * (1.0 / low - 1.0 / high)


class Iso8608Road:
    """One realization: height(distance) in m, a pure function of (class, seed, distance)."""

    def __init__(self, road_class: str, seed: int, band: tuple[float, float] = BAND, components: int = COMPONENTS):
        self.road_class = CLASSES[class_index(road_class)]
        self.seed, self.band = seed, band
        rng = np.random.default_rng(seed)
        edges = np.geomspace(band[0], band[1], components + 1)
        low, high = edges[:-1], edges[1:]
        variance = band_variance(low, high, road_class)
        self.amplitude_m = np.sqrt(2.0 * variance)
        # Log-uniform inside each bin, then the phases: this draw order is part of the seed's meaning.
        self.spatial_frequency = np.exp(rng.uniform(np.log(low), np.log(high)))
        self.phase = rng.uniform(0.0, 2.0 * math.pi, components)
        self._wavenumber = 2.0 * math.pi * self.spatial_frequency
        self.rms_m = float(np.sqrt(variance.sum()))
        self.height_at_start_m = self.height(0.0)  # profiles shift by it, so a road starts at 0 m

    def height(self, distance_m):
        """z at distance_m (scalar or array, m along the road)."""
        x = np.asarray(distance_m, dtype=float)
        flat = x.reshape(-1)
        out = np.empty(flat.size)
        for start in range(0, flat.size, _CHUNK):
            block = flat[start:start + _CHUNK]
            out[start:start + _CHUNK] = np.cos(np.outer(block, self._wavenumber) + self.phase) @ self.amplitude_m
        return float(out[0]) if x.ndim == 0 else out.reshape(x.shape)


@functools.lru_cache(maxsize=16)
def iso8608_road(road_class: str, seed: int) -> Iso8608Road:
    """The realization for (class, seed), built once per process."""
    return Iso8608Road(road_class, seed)


def vehicle_speed():
    """The speed a road along a distance is driven at: distance = vehicle_speed (t - start_time)."""
    return setting(10.0, "m/s", "the speed the road is driven at: distance = vehicle_speed (t - start_time)",
                   **POSITIVE)


@dataclass(frozen=True)
class Iso8608Parameters(Settings):
    error = ProfileError
    start_time: float = setting(0.5, "s", "when the road starts (at 0 m, no step)", minimum=0.0)
    vehicle_speed: float = vehicle_speed()
    road_class: str = setting("C", "", "ISO 8608 class A..H")
    seed: int = setting(0, "", "the random phases' seed", minimum=0)

    def __post_init__(self):
        super().__post_init__()
        try:
            object.__setattr__(self, "road_class", CLASSES[class_index(self.road_class)])
        except ValueError as error:
            raise ProfileError(str(error)) from None


class Iso8608:
    """A random road of an ISO 8608 class, the same for the same (class, seed), driven at vehicle_speed."""

    Parameters = Iso8608Parameters

    def __init__(self, parameters: Iso8608Parameters):
        self.parameters = parameters
        self.surface = iso8608_road(parameters.road_class, parameters.seed)

    def height(self, t):
        """0 before start_time, then the realization along vehicle_speed (t - start_time), shifted to start at 0."""
        t = np.asarray(t, dtype=float) - self.parameters.start_time
        along = np.maximum(t, 0.0)
        heights = self.surface.height(self.parameters.vehicle_speed * along) - self.surface.height_at_start_m
        return np.where(t >= 0.0, heights, 0.0)
