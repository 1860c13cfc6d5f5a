import numpy as np
import pytest

from road_profile.profiles import PROFILES
from road_profile.roads import ProfileError, make_road, road_height


def test_every_profile_is_zero_before_its_start():
    t = np.linspace(0.0, 0.49, 50)
    for profile in PROFILES:
        if profile == "file":
            continue  # needs a file: test_road_file.py
        assert np.all(road_height(make_road(profile, start_time=0.5), t) == 0.0)


def test_report_defaults():
    assert make_road("sine").amplitude == 0.05          # report §4.1
    assert make_road("ramp-step-ramp").amplitude == 0.075  # report §4.1: 7.5 cm


def test_step_and_sine_values():
    step = make_road("step", amplitude=0.05, start_time=1.0)
    assert road_height(step, 1.0) == 0.05 and road_height(step, 0.999) == 0.0
    sine = make_road("sine", amplitude=0.05, frequency=2.0, start_time=0.0)
    assert road_height(sine, 0.125) == pytest.approx(0.05)


def test_ramp_step_ramp_is_a_trapezoid_with_the_mean_height_on_its_plateau():
    road = make_road("ramp-step-ramp", start_time=0.0, ramp_duration=0.5, hold_duration=2.0)
    assert road_height(road, 0.25) == pytest.approx(0.0375)
    assert road_height(road, 1.5) == pytest.approx(0.075)
    assert road_height(road, 2.75) == pytest.approx(0.0375)
    assert road_height(road, 4.0) == 0.0


@pytest.mark.parametrize("shape,quarter", [("one_minus_cos", 0.5), ("half_sine", np.sqrt(0.5))])
def test_bump_shapes(shape, quarter):
    road = make_road("bump", amplitude=0.1, start_time=0.0, bump_length=1.0, bump_shape=shape)
    assert road_height(road, 0.5) == pytest.approx(0.1)
    assert road_height(road, 0.25) == pytest.approx(0.1 * quarter)
    assert road_height(road, 1.5) == 0.0


@pytest.mark.parametrize("kwargs,message", [
    ({"profile": "cobbles"}, "profile must be one of"),
    ({"frequency": 0.0}, "frequency must be > 0"),
    ({"amplitude": float("nan")}, "amplitude must be a finite number"),
    ({"start_time": -1.0}, "start_time must be a finite number >= 0 s"),
])
def test_bad_settings_are_refused(kwargs, message):
    with pytest.raises(ProfileError, match=message):
        make_road(**kwargs)
