"""Property-based: every valid road setting gives finite heights bounded by its amplitude."""
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from road_profile.recorded import TabulatedRoad
from road_profile.roads import ProfileError, make_road, pick_road, road_height

SHAPED = ("step", "sine", "ramp-step-ramp", "bump", "chirp", "multisine")  # heights within +-amplitude

finite = st.floats(min_value=-1.0, max_value=1.0, allow_nan=False, allow_subnormal=False)  # settings refuse them
duration = st.floats(0, 5, allow_subnormal=False)
positive = st.floats(min_value=1e-3, max_value=20.0)


@settings(max_examples=200, deadline=None)
@given(profile=st.sampled_from(SHAPED), amplitude=finite, frequency=positive, start=duration,
       ramp=positive, hold=duration, length=positive, times=st.lists(st.floats(-10, 60), min_size=1))
def test_heights_are_finite_and_bounded(profile, amplitude, frequency, start, ramp, hold, length, times):
    road = pick_road(profile, {"amplitude": amplitude, "frequency": frequency, "start_time": start,
                               "ramp_duration": ramp, "hold_duration": hold, "bump_length": length})
    heights = np.asarray(road_height(road, np.array(times)))
    assert np.all(np.isfinite(heights))
    assert np.all(np.abs(heights) <= abs(amplitude) + 1e-12)
    assert np.all(heights[np.array(times) < start] == 0.0)


@given(st.one_of(st.floats(allow_nan=True, allow_infinity=True).filter(lambda x: not np.isfinite(x)),
                 st.text(max_size=3), st.booleans()))
def test_non_finite_or_non_numeric_amplitudes_are_refused(value):
    try:
        make_road("sine", amplitude=value)
    except ProfileError as error:
        assert "amplitude" in str(error)
    else:
        raise AssertionError("accepted a bad amplitude")


@given(st.lists(st.tuples(st.floats(-1e3, 1e3), st.floats(-1, 1)), min_size=1, max_size=50))
def test_tabulated_road_interpolates_or_refuses(points):
    times = np.array([p[0] for p in points])
    heights = np.array([p[1] for p in points])
    try:
        road = TabulatedRoad(times, heights)
    except ProfileError:
        assert np.any(np.diff(times) <= 0)
        return
    np.testing.assert_array_equal(road.height(times), heights)
