import math

import numpy as np
import pytest

from road_profile.roads import (
    Plateau,
    ProfileError,
    make_road,
    peak_height,
    plateau,
    road_height,
    road_names,
    road_node_specs,
    steady_frequency,
)

BUILT_IN = ("bump", "chirp", "file", "iso8608", "multisine", "ramp-step-ramp", "sine", "step")


def test_the_built_in_roads_are_registered_by_their_entry_points():
    assert set(BUILT_IN) <= set(road_names())


def test_every_profile_is_zero_before_its_start():
    t = np.linspace(0.0, 0.49, 50)
    for profile in BUILT_IN:
        if profile == "file":
            continue  # needs a file: test_road_file.py
        assert np.all(road_height(make_road(profile, start_time=0.5), t) == 0.0)


def test_report_defaults():
    assert make_road("sine").parameters.amplitude == 0.05          # report §4.1
    assert make_road("ramp-step-ramp").parameters.amplitude == 0.075  # report §4.1: 7.5 cm
    assert make_road("chirp").parameters.amplitude == make_road("multisine").parameters.amplitude == 0.01


def test_what_the_metrics_read_of_a_road_is_its_optional_members_or_their_defaults():
    assert plateau(make_road("step", amplitude=0.03, start_time=0.2)) == Plateau(0.03, 0.2, math.inf)
    ramps = make_road("ramp-step-ramp", start_time=0.5, ramp_duration=0.5, hold_duration=2.0)
    assert plateau(ramps) == Plateau(0.075, 0.5, 3.0)   # the plateau ends where the down-ramp starts
    assert plateau(make_road("sine")) is None and plateau(make_road("iso8608")) is None
    assert steady_frequency(make_road("sine", frequency=2.5)) == 2.5 and steady_frequency(make_road("bump")) is None
    assert peak_height(make_road("bump", amplitude=0.02)) == 0.02 and peak_height(make_road("iso8608")) == 0.0


def test_the_road_node_declares_the_profile_the_roads_parameters_and_its_own():
    names = [spec.name for spec in road_node_specs("sine")]
    assert names == ["profile", "amplitude", "frequency", "start_time", "mode", "time_step", "track",
                     "preview_time", "preview_delay", "preview_noise_std", "preview_seed"]
    assert [spec.name for spec in road_node_specs("iso8608")][1:5] == ["start_time", "vehicle_speed", "road_class",
                                                                       "seed"]
    amplitude = road_node_specs("ramp-step-ramp")[1]
    assert (amplitude.name, amplitude.unit, amplitude.default) == ("amplitude", "m", 0.075)
    assert road_node_specs("step")[0].read_only and "recorded" in road_node_specs("step")[0].choices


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
    ({"profile": "cobbles"}, "profile must be one of bump, chirp, "),
    ({"profile": "sine", "frequency": 0.0}, "frequency must be > 0"),
    ({"amplitude": float("nan")}, "amplitude must be a finite number"),
    ({"start_time": -1.0}, "start_time must be a finite number >= 0 s"),
    ({"profile": "step", "frequency": 2.0}, "road 'step' has no parameter 'frequency'; its parameters: amplitude, "
                                            "start_time"),
])
def test_bad_settings_are_refused(kwargs, message):
    with pytest.raises(ProfileError, match=message):
        make_road(**kwargs)
