"""Property-based: metrics of any finite signal are finite or None, never NaN, and scale as defined."""
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from quartercar_analysis.comfort import COMFORT_REACTIONS
from quartercar_analysis.metrics import run_metrics, step_metrics
from quartercar_plant.model import QuarterCarParameters
from road_profile.roads import make_road

signal = arrays(np.float64, st.integers(2, 400), elements=st.floats(-1.0, 1.0))


@settings(max_examples=150, deadline=None)
@given(x1=signal, profile=st.sampled_from(["step", "sine", "ramp-step-ramp", "bump"]))
def test_metrics_are_numbers_or_none(x1, profile):
    n = x1.size
    t = np.arange(n) * 1e-3
    rng = np.random.default_rng(n)
    x2, accel, force, road = (rng.uniform(-1, 1, n) for _ in range(4))
    m = run_metrics(t, x1, x2, accel, force, road, QuarterCarParameters(), make_road(profile))
    for key, value in m.items():
        if key == "comfort_reaction" and value is not None:  # the one label: ISO 2631-1 Annex C's words
            assert set(value.split(" / ")) <= {name for _, _, name in COMFORT_REACTIONS}, value
            continue
        assert value is None or isinstance(value, bool) or math.isfinite(value), (key, value)


@given(x1=signal, exponent=st.integers(-6, 6))
def test_step_metrics_are_invariant_to_scaling_signal_and_height_together(x1, exponent):
    scale = 2.0 ** exponent  # exact in floating point, so threshold crossings cannot flip
    t = np.arange(x1.size) * 1e-3
    a = step_metrics(t, x1, 0.05, 0.0)
    b = step_metrics(t, x1 * scale, 0.05 * scale, 0.0)
    for key in ("rise_time_s", "settling_time_s", "overshoot_pct"):
        if a[key] is None:
            assert b[key] is None
        else:
            assert b[key] is not None and math.isclose(a[key], b[key], rel_tol=1e-6, abs_tol=1e-9), key
