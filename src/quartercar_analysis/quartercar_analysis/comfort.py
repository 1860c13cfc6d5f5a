"""ISO 2631-1 ride comfort from the body's vertical acceleration (no ROS imports).

The Wk weighting (vertical, ISO 2631-1:1997 Annex A; parameters as ISO 8041 tabulates them) is the
product of four analog sections:
- band limiting: 2nd-order Butterworth (Q = 1/sqrt 2) high-pass at f1 = 0.4 Hz and low-pass at f2 = 100 Hz;
- acceleration-velocity transition: (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2), f3 = f4 = 12.5 Hz, Q4 = 0.63;
- upward step: (1 + s/(Q5 w5) + s^2/w5^2) / (1 + s/(Q6 w6) + s^2/w6^2) (w5/w6)^2,
  f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91; gain K = 1.
Each section is discretized by the bilinear transform prewarped at its own corner frequency and
the sections run in cascade (second-order sections) at the recording's rate. At 1 kHz the digital
gain is within 0.03 % of the analog one up to 16 Hz and 1.4 % at 80 Hz.

The weighted RMS a_w and the vibration dose value VDV = (integral of a_w(t)^4 dt)^(1/4) are taken
over the whole record. The comfort reactions are ISO 2631-1 Annex C's; its ranges overlap, and
every one that holds a_w is reported. Here a_w is the sprung mass's vertical acceleration, a proxy
for the seat's (the model has no seat).
"""
from __future__ import annotations

import functools
import math

import numpy as np
from scipy import signal

WK = {"f1": 0.4, "q1": 1.0 / math.sqrt(2.0), "f2": 100.0, "q2": 1.0 / math.sqrt(2.0),
      "f3": 12.5, "f4": 12.5, "q4": 0.63, "f5": 2.37, "q5": 0.91, "f6": 3.35, "q6": 0.91, "k": 1.0}

# ISO 2631-1 Annex C: (lower, upper) m/s^2 of each likely reaction, half-open [lower, upper).
COMFORT_REACTIONS = (
    (0.0, 0.315, "not uncomfortable"),
    (0.315, 0.63, "a little uncomfortable"),
    (0.5, 1.0, "fairly uncomfortable"),
    (0.8, 1.6, "uncomfortable"),
    (1.25, 2.5, "very uncomfortable"),
    (2.0, math.inf, "extremely uncomfortable"),
)
COMFORT_METRICS = ("weighted_rms_body_accel_mps2", "vdv_body_accel_mps1_75", "comfort_reaction")


def _sections(sample_rate_hz: float | None = None) -> list[tuple[list, list, float]]:
    """Analog (numerator, denominator, corner rad/s) of each Wk section, highest power of s first."""
    w = {name: 2.0 * math.pi * value for name, value in WK.items() if name.startswith("f")}
    sections = [([1.0, 0.0, 0.0], [1.0, w["f1"] / WK["q1"], w["f1"] ** 2], w["f1"]),
                ([w["f2"] ** 2], [1.0, w["f2"] / WK["q2"], w["f2"] ** 2], w["f2"]),
                ([1.0 / w["f3"], 1.0], [1.0 / w["f4"] ** 2, 1.0 / (WK["q4"] * w["f4"]), 1.0], w["f4"]),
                ([(1.0 / w["f5"] ** 2) * (w["f5"] / w["f6"]) ** 2,
                  (1.0 / (WK["q5"] * w["f5"])) * (w["f5"] / w["f6"]) ** 2,
                  (w["f5"] / w["f6"]) ** 2],
                 [1.0 / w["f6"] ** 2, 1.0 / (WK["q6"] * w["f6"]), 1.0], w["f6"])]
    if sample_rate_hz is not None and WK["f2"] >= sample_rate_hz / 2.0:
        # Nothing above the record's Nyquist frequency is left to band-limit.
        sections.pop(1)
    return sections


def wk_analog_gain(frequency_hz):
    """|Wk(j 2 pi f)| of the analog weighting (the standard's definition)."""
    omega = 2.0 * math.pi * np.asarray(frequency_hz, dtype=float)
    response = WK["k"] * np.ones_like(omega, dtype=complex)
    for numerator, denominator, _ in _sections():
        response = response * signal.freqs(numerator, denominator, omega)[1]
    return np.abs(response)


def wk_sos(sample_rate_hz: float) -> np.ndarray:
    """Wk as digital second-order sections at sample_rate_hz (bilinear, each section prewarped at its corner)."""
    return _wk_sos(float(sample_rate_hz)).copy()


@functools.lru_cache(maxsize=16)
def _wk_sos(sample_rate_hz: float) -> np.ndarray:
    # Designed once per rate: the design costs many times the filtering of a run (a batch computes thousands).
    if not sample_rate_hz > 4.0 * WK["f4"]:
        raise ValueError(f"the Wk weighting needs a sample rate above {4 * WK['f4']:g} Hz, got {sample_rate_hz}")
    rows = []
    for numerator, denominator, corner in _sections(sample_rate_hz):
        # scipy's bilinear maps s = 2 fs (z-1)/(z+1); this fs makes the map exact at the corner frequency.
        warped_rate = corner / (2.0 * math.tan(corner / (2.0 * sample_rate_hz)))
        b, a = signal.bilinear(numerator, denominator, warped_rate)
        b, a = np.pad(b, (0, 3 - b.size)), np.pad(a, (0, 3 - a.size))
        rows.append(np.concatenate([b / a[0], a / a[0]]))
    sos = np.array(rows)
    sos[0, :3] *= WK["k"]
    return sos


def wk_weighted(acceleration_mps2, sample_rate_hz: float) -> np.ndarray:
    """a_w(t): the acceleration through Wk, from rest (along the last axis: each row of several records)."""
    return signal.sosfilt(_wk_sos(float(sample_rate_hz)), np.asarray(acceleration_mps2, dtype=float), axis=-1)


def rms(values) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


def vibration_dose_value(weighted_mps2, sample_rate_hz: float) -> float:
    """VDV in m/s^1.75: (sum a_w^4 dt)^(1/4)."""
    return float(vibration_dose_values(np.asarray(weighted_mps2, dtype=float), sample_rate_hz))


def vibration_dose_values(weighted_mps2: np.ndarray, sample_rate_hz: float) -> np.ndarray:
    """vibration_dose_value along the last axis."""
    # square twice: numpy's general power (** 4) takes a hundred times as long
    return (np.sum(np.square(np.square(weighted_mps2)), axis=-1) / sample_rate_hz) ** 0.25


def comfort_reactions(weighted_rms_mps2: float) -> tuple[str, ...]:
    """Every Annex C reaction whose range holds a_w (the ranges overlap, so often two)."""
    return tuple(name for lower, upper, name in COMFORT_REACTIONS if lower <= weighted_rms_mps2 < upper)


def comfort_metrics(time_s, acceleration_mps2) -> dict:
    """Weighted RMS, VDV and comfort reaction of a record; None where undefined (too short, no IMU)."""
    return comfort_metrics_rows(time_s, np.asarray(acceleration_mps2, dtype=float)[None])[0]


def comfort_metrics_rows(time_s, acceleration_mps2) -> list[dict]:
    """comfort_metrics of each row of acceleration_mps2 (runs, samples), every run on the same step times: the
    rows filtered together, along the last axis."""
    time_s, acceleration = np.asarray(time_s, dtype=float), np.asarray(acceleration_mps2, dtype=float)
    out = [dict.fromkeys(COMFORT_METRICS) for _ in range(len(acceleration))]
    if time_s.size < 2:
        return out
    rate = 1.0 / float(np.median(np.diff(time_s)))  # realtime stamps jitter: the median step is the rate
    if not rate > 4.0 * WK["f4"]:
        return out
    finite = np.flatnonzero(np.all(np.isfinite(acceleration), axis=-1))
    if finite.size == 0:
        return out
    rows = acceleration if finite.size == len(acceleration) else acceleration[finite]
    weighted = wk_weighted(rows, rate)
    a_w = np.sqrt(np.mean(np.square(weighted), axis=-1))
    vdv = vibration_dose_values(weighted, rate)
    for i, weighted_rms, dose in zip(finite.tolist(), a_w.tolist(), vdv.tolist()):
        out[i].update(weighted_rms_body_accel_mps2=weighted_rms, vdv_body_accel_mps1_75=dose,
                      comfort_reaction=" / ".join(comfort_reactions(weighted_rms)))
    return out
