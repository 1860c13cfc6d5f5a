"""What a node declares and what a Scenario routes `--set NAME=VALUE` by come from one source: the plant node
declares exactly the specs of node_settings.declared_settings(model), a controller node its controller's
Parameters and schedule.HOST_PARAMETERS, the road node road_node_specs(profile)."""
import pytest
from rclpy.parameter import Parameter

from quartercar_controller.controller_node import ControllerNode
from quartercar_plant.node_settings import declared_settings
from quartercar_plant.plant_node import PlantNode
from quartercar_scenario.scenario import Scenario, node_specs
from road_profile.road_node import RoadNode
from road_profile.roads import road_node_specs

IMPLICIT = {"use_sim_time", "start_type_description_service"}  # rclpy's own


@pytest.fixture(autouse=True)
def ros(rclpy_initialised):
    return rclpy_initialised


def declared(node) -> set[str]:
    try:
        return set(node.list_parameters([], 0).names) - IMPLICIT
    finally:
        node.destroy_node()


@pytest.mark.parametrize("model", ["quarter", "half", "full"])
def test_the_plant_declares_what_the_scenario_routes_by(model):
    names = declared(PlantNode(parameter_overrides=[Parameter("model", value=model)]))
    assert names == {spec.name for cls in declared_settings(model) for spec in cls.specs()}
    assert names <= set(node_specs()["plant"])  # every model's, in the routing


@pytest.mark.parametrize("controller", ["pid", "lqr", "skyhook"])
def test_a_controller_node_declares_what_the_scenario_routes_by(controller):
    names = declared(ControllerNode(controller))
    assert names == set(node_specs()[Scenario.node_name(controller)])


@pytest.mark.parametrize("profile", ["step", "iso8608", "chirp"])
def test_the_road_node_declares_what_the_scenario_routes_by(profile):
    names = declared(RoadNode(parameter_overrides=[Parameter("profile", value=profile)]))
    assert names <= set(node_specs()["road"])
    assert names == {spec.name for spec in road_node_specs(profile)}
