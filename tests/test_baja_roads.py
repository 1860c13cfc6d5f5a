"""The roads of a Baja course (road_profile.baja): heights against hand-computed values, the registry's listing,
refusals naming the setting (exit 2 in the CLI), every track of the half and full car, and one short offline
simulate per road."""
import json
import math
import subprocess

import numpy as np
import pytest

import quartercar
from quartercar_analysis.vehicle_offline import run_vehicle_offline
from quartercar_controller.interface import host
from quartercar_plant.vehicles import CORNERS, VehicleParameters
from quartercar_scenario.scenario import Scenario, ScenarioError
from road_profile.roads import ProfileError, describe, make_road, peak_height, road_height, road_names

BAJA = ("drop", "jump", "log", "pothole", "whoops")


def heights_at(road, distances_m):
    """The road's heights where the wheel has driven distances_m since start_time."""
    p = road.parameters
    return road_height(road, p.start_time + np.asarray(distances_m, dtype=float) / p.vehicle_speed)


def test_the_jump_rises_over_its_ramp_drops_to_the_gap_and_climbs_the_landings_face():
    road = make_road("jump")   # 0.3 m over 2.5 m, a 2 m gap, a 0.5 m face, a 3 m landing, at 10 m/s from 0.5 s
    x = [0.0, 1.0, 2.4, 2.5, 3.5, 4.5, 4.75, 5.0, 6.5, 7.9, 8.0, 20.0]
    # 0.3 x / 2.5; the gap; 0.3 (x - 4.5) / 0.5; 0.3 (1 - (x - 5) / 3)
    expected = [0.0, 0.12, 0.288, 0.0, 0.0, 0.0, 0.15, 0.3, 0.15, 0.01, 0.0, 0.0]
    np.testing.assert_allclose(heights_at(road, x), expected, rtol=0, atol=1e-12)
    assert road_height(road, 0.75) == 0.0 and road_height(road, 0.75 - 1e-9) > 0.2999  # the lip: a true step
    slow = make_road("jump", vehicle_speed=5.0, start_time=1.0, jump_ramp_height=0.5, jump_ramp_length=2.0,
                     jump_gap_length=0.0, jump_face_length=0.0, jump_landing_length=4.0)
    # No gap: up 0.25 m/m to the top at 2 m (t = 1.4 s), then down 0.125 m/m to the ground at 6 m (t = 2.2 s)
    np.testing.assert_allclose(road_height(slow, np.array([0.9, 1.2, 1.4, 1.6, 2.2])),
                               [0.0, 0.25, 0.5, 0.375, 0.0], rtol=0, atol=1e-12)
    wall = make_road("jump", jump_gap_length=1.0, jump_face_length=0.0)   # a vertical face at 3.5 m
    np.testing.assert_allclose(heights_at(wall, [3.499, 3.5, 5.0]), [0.0, 0.3, 0.15], rtol=0, atol=1e-12)
    assert peak_height(road) == 0.3


@pytest.mark.parametrize("sets,x,expected", [
    # a circular arc of chord 0.3 m and height 0.1 m: radius (0.15^2 + 0.1^2) / 0.2 = 0.1625 m, centre 0.0625 m
    # below the ground: at 0.1 m from the middle sqrt(0.1625^2 - 0.1^2) - 0.0625
    ({}, [0.0, 0.05, 0.15, 0.25, 0.3], [0.0, math.sqrt(0.1625 ** 2 - 0.01) - 0.0625, 0.1,
                                        math.sqrt(0.1625 ** 2 - 0.01) - 0.0625, 0.0]),
    # a semicircle of radius 0.15 m: 0.09 m from its middle it is 0.12 m high (3-4-5)
    ({"log_height": 0.15, "log_length": 0.3}, [0.06, 0.15, 0.24], [0.12, 0.15, 0.12]),
    # half a cosine: log_height sin(pi x / L), half its height at L / 6
    ({"log_shape": "half_cosine", "log_height": 0.2, "log_length": 0.6}, [0.1, 0.3, 0.5, 0.7],
     [0.1, 0.2, 0.1, 0.0]),
])
def test_the_log_is_its_arc_or_half_cosine(sets, x, expected):
    np.testing.assert_allclose(heights_at(make_road("log", **sets), x), expected, rtol=0, atol=1e-12)


def test_whoops_are_count_bumps_crest_to_crest_then_flat():
    road = make_road("whoops", whoops_count=3, whoops_height=0.2, whoops_spacing=2.0, vehicle_speed=8.0)
    x = [0.5, 1.0, 2.0, 3.0, 5.5, 6.0, 7.0]   # crests at 1, 3, 5 m; the series ends at 6 m
    np.testing.assert_allclose(heights_at(road, x), [0.1, 0.2, 0.0, 0.2, 0.1, 0.0, 0.0], rtol=0, atol=1e-12)


def test_the_pothole_and_the_drop_are_steps_down():
    hole = make_road("pothole", pothole_depth=0.08, pothole_length=0.4)
    np.testing.assert_allclose(heights_at(hole, [0.0, 0.2, 0.399, 0.4, 1.0]), [-0.08, -0.08, -0.08, 0.0, 0.0],
                               rtol=0, atol=1e-12)
    drop = make_road("drop", drop_height=0.25)
    np.testing.assert_allclose(heights_at(drop, [0.0, 10.0, 500.0]), [-0.25] * 3, rtol=0, atol=0)
    assert peak_height(hole) == 0.08 and peak_height(drop) == 0.25


@pytest.mark.parametrize("profile", BAJA)
def test_every_baja_road_is_zero_before_its_start(profile):
    road = make_road(profile, start_time=1.0)
    assert np.all(road_height(road, np.linspace(0.0, 0.999, 100)) == 0.0)


def test_the_registry_lists_them_with_their_units_and_ranges():
    assert set(BAJA) <= set(road_names())
    listed = json.loads(subprocess.run(["quartercar", "roads", "--json"], capture_output=True, text=True,
                                       timeout=60, check=True).stdout)
    by_name = {road["name"]: road for road in listed}
    for profile in BAJA:
        assert by_name[profile] == describe(profile)
        assert by_name[profile]["class"].startswith("road_profile.baja:")
    jump = {p["name"]: p for p in by_name["jump"]["parameters"]}
    assert list(jump) == ["start_time", "vehicle_speed", "jump_ramp_height", "jump_ramp_length", "jump_gap_length",
                          "jump_face_length", "jump_landing_length"]
    assert (jump["jump_ramp_height"]["unit"], jump["jump_ramp_height"]["range"]) == ("m", "(0, 2]")
    assert jump["jump_gap_length"]["range"] == "[0, 100]"


@pytest.mark.parametrize("profile,sets,message", [
    ("log", {"log_height": 0.2}, "log_height must be <= log_length / 2 = 0.15 m for a circular_arc"),
    ("log", {"log_shape": "square"}, "log_shape must be one of circular_arc, half_cosine, got 'square'"),
    ("jump", {"jump_ramp_height": 50.0}, "jump_ramp_height must be <= 2, got 50.0"),
    ("jump", {"jump_gap_length": -1.0}, "jump_gap_length must be in [0, 100], got -1.0"),
    ("whoops", {"whoops_count": 0}, "whoops_count must be in [1, 1000], got 0"),
    ("whoops", {"whoops_count": 2.5}, "whoops_count must be an integer in [1, 1000], got 2.5"),
    ("pothole", {"pothole_length": 0.0}, "pothole_length must be > 0, got 0.0"),
    ("drop", {"vehicle_speed": 0.0}, "vehicle_speed must be > 0, got 0.0"),
])
def test_a_bad_setting_is_refused_naming_it(profile, sets, message):
    with pytest.raises(ProfileError) as error:
        make_road(profile, **sets)
    assert str(error.value).startswith(message)


def test_the_cli_refuses_a_bad_setting_in_one_line_with_exit_2():
    result = subprocess.run(["quartercar", "simulate", "--profile", "log", "--set", "log_height=0.2",
                             "--duration", "1"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert result.stderr.strip() == ("quartercar: error: road: log_height must be <= log_length / 2 = 0.15 m for a "
                                     "circular_arc (a semicircle at most), got 0.2")


def test_every_track_of_the_full_car_gets_its_road_the_right_one_its_own_settings():
    sets = {"model": "full", "vehicle_speed": 8.89}   # 1.778 m wheelbase: the rear wheels 200 steps later
    nodes = {spec.name: spec.parameters for spec in
             Scenario(profile="whoops", sets=sets, right_road={"whoops_height": 0.1}).nodes()}
    assert "whoops_height" not in nodes["road_left"]   # the left road's own default
    assert nodes["road_right"]["whoops_height"] == 0.1
    assert nodes["road_left"]["vehicle_speed"] == nodes["road_right"]["vehicle_speed"] == nodes["plant"][
        "vehicle_speed"] == 8.89
    with pytest.raises(ScenarioError, match=r"^right_road: whoops_height must be <= 2, got 5.0"):
        Scenario(profile="whoops", sets=sets, right_road={"whoops_height": 5.0})
    left, right = make_road("whoops", vehicle_speed=8.89), make_road("whoops", vehicle_speed=8.89, whoops_height=0.1)
    passive = [host("passive", {}, 1e-3) for _ in CORNERS["full"]]
    car = run_vehicle_offline("full", VehicleParameters(), [left, right], passive, 2.0, vehicle_speed=8.89)
    t = car.time_s
    np.testing.assert_allclose(car.road_m[:, 0], road_height(left, t), rtol=0, atol=1e-12)    # front left
    np.testing.assert_allclose(car.road_m[:, 1], road_height(right, t), rtol=0, atol=1e-12)   # front right
    np.testing.assert_allclose(car.road_m[200:, 2], road_height(left, t[:-200]), rtol=0, atol=1e-12)   # rear left
    np.testing.assert_allclose(car.road_m[200:, 3], road_height(right, t[:-200]), rtol=0, atol=1e-12)
    assert np.max(car.road_m[:, 0]) > 0.19 and np.max(car.road_m[:, 3]) > 0.09


@pytest.mark.parametrize("profile,sets", [
    ("jump", {"jump_gap_length": 1.0}), ("log", {"log_shape": "half_cosine"}), ("whoops", {"whoops_count": 3}),
    ("pothole", {"pothole_depth": 0.05}), ("drop", {"drop_height": 0.1}),
])
def test_one_offline_simulate_per_road_drives_over_it(profile, sets):
    run = quartercar.simulate(profile=profile, controller="passive", duration=6.0, engine="offline",
                              set={"vehicle_speed": 8.0, **sets})
    road = make_road(profile, vehicle_speed=8.0, **sets)
    assert {k: run.parameters["road"][k] for k in sets} == sets   # the run used these settings
    np.testing.assert_allclose(run.road, road_height(road, run.t), rtol=0, atol=1e-12)
    assert np.max(np.abs(run.wheel)) > 0.3 * peak_height(road)
    # Long after the road, every spring is relaxed again: body and wheel rest on the road's last level
    end = float(run.road[-1])
    assert abs(run.body[-1] - end) < 1e-4 and abs(run.wheel[-1] - end) < 1e-4
