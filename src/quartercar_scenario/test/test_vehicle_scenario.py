"""Scenarios of a half or full car: which nodes the runner starts, and the refused combinations."""
import pytest

from quartercar_common import contract
from quartercar_plant.vehicles import CORNERS, TRACKS
from quartercar_scenario.scenario import Scenario, ScenarioError


def by_name(specs):
    return {spec.name: spec for spec in specs}


def test_quarter_car_scenario_keeps_its_nodes():
    specs = by_name(Scenario(controller="pid", duration=1.0).nodes())
    assert list(specs) == ["road", "pid_controller", "plant"]
    assert "corner" not in specs["pid_controller"].parameters and "track" not in specs["road"].parameters


def test_half_car_gets_a_controller_per_corner_and_swaps_per_corner():
    scenario = Scenario(controller="pid", duration=2.0, sets={"model": "half", "kp": 1000.0},
                        swaps=[(1.0, "passive")])
    specs = by_name(scenario.nodes())
    assert list(specs) == ["road", "pid_controller_front", "pid_controller_rear", "passive_controller_front",
                           "passive_controller_rear", "plant"]
    assert specs["pid_controller_rear"].parameters["corner"] == "rear"
    assert specs["pid_controller_rear"].parameters["kp"] == 1000.0
    plant = specs["plant"].parameters
    assert plant["model"] == "half" and plant["active_controller"] == "pid_controller"   # the plant adds _corner
    assert plant["min_state_subscribers"] == 5          # four controllers and the recorder
    assert scenario.label == "step-pid-half"


def test_full_car_gets_a_road_per_track_with_the_right_track_overrides():
    specs = by_name(Scenario(profile="bump", controller="passive", duration=1.0, sets={"model": "full"},
                             right_road={"amplitude": 0.0, "start_time": 0.7}).nodes())
    assert [n for n in specs if n.startswith("road")] == ["road_left", "road_right"]
    left, right = specs["road_left"].parameters, specs["road_right"].parameters
    assert (left["track"], right["track"]) == ("left", "right")
    assert "amplitude" not in left and right["amplitude"] == 0.0 and right["start_time"] == 0.7
    assert [n for n in specs if n.startswith("passive")] == [f"passive_controller_{c}" for c in CORNERS["full"]]


@pytest.mark.parametrize("kwargs,message", [
    ({"sets": {"model": "half", "sprung_mass": 100.0}}, "^sprung_mass: a parameter of the quarter car"),
    ({"sets": {"pitch_inertia": 100.0}}, "^pitch_inertia: a parameter of the half and full car"),
    ({"sets": {"model": "tricycle"}}, "model must be one of quarter, half, full"),
    ({"sets": {"model": "half"}, "right_road": {"amplitude": 0.0}}, "only the full car"),
    ({"sets": {"model": "full"}, "right_road": {"bumpiness": 1.0}},
     "^right_road bumpiness: not a setting of the step road; known: amplitude, preview_delay, preview_noise_std, "
     "preview_seed, preview_time, profile, start_time"),
    ({"sets": {"model": "full"}, "right_road": {"profile": "sine", "frequency": -1.0}}, "frequency must be > 0"),
    ({"sets": {"model": "full"}, "right_road": {"profile": "gravel"}}, "^right_road: profile must be one of bump, "),
    ({"sets": {"corner": "front"}}, "^corner: the setting model gives it"),
    ({"sets": {"model": "full", "sensor_position_noise_std": 0.001}}, "the sensor model is the quarter car's"),
])
def test_bad_vehicle_scenarios_are_refused(kwargs, message):
    with pytest.raises(ScenarioError, match=message):
        Scenario(duration=1.0, **kwargs)


def test_contract_topics_cover_every_corner_and_track():
    for model in CORNERS:
        topics = contract.loop_topic_types(CORNERS[model], TRACKS[model])
        assert set(topics) <= set(contract.ALL_TOPIC_TYPES)
    assert set(contract.loop_topic_types(CORNERS["quarter"], TRACKS["quarter"])) == set(contract.TOPIC_TYPES)
    assert contract.actuator_force_stamped_topic("rear_left") == "/actuator/rear_left/force_stamped"
    assert contract.road_sample_topic("right") == "/road/right/sample"
