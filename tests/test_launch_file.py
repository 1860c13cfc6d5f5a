"""launch/simulate.launch.py without launch installed: fake launch and launch_ros modules record what it builds,
and the nodes must be Scenario.nodes()' (what `quartercar simulate` starts) plus the recorder and the two
robot_state_publishers."""
import importlib.util
import json
import os
import sys
import types

import pytest
from ament_index_python.packages import get_package_share_directory

from quartercar_common import contract
from quartercar_plant.description import robot_description
from quartercar_plant.model import QuarterCarParameters
from quartercar_plant.stepping import LoopSettings
from quartercar_plant.vehicles import VehicleParameters
from quartercar_scenario.scenario import Scenario


class Recorded:
    """Any launch class: keeps its arguments."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


def fake_modules():
    made = {}
    for module, names in {"launch": ["LaunchDescription"],
                          "launch.actions": ["DeclareLaunchArgument", "EmitEvent", "OpaqueFunction",
                                             "RegisterEventHandler"],
                          "launch.event_handlers": ["OnProcessExit"], "launch.events": ["Shutdown"],
                          "launch.substitutions": ["LaunchConfiguration"],
                          "launch_ros": [], "launch_ros.actions": ["Node"],
                          "launch_ros.parameter_descriptions": ["ParameterValue"]}.items():
        made[module] = types.ModuleType(module)
        for name in names:
            setattr(made[module], name, type(name, (Recorded,), {}))
    return made


@pytest.fixture
def launch_file(monkeypatch):
    for name, module in fake_modules().items():
        monkeypatch.setitem(sys.modules, name, module)
    path = os.path.join(get_package_share_directory("quartercar"), "launch", "simulate.launch.py")
    spec = importlib.util.spec_from_file_location("simulate_launch", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def launched(launch_file, **arguments):
    """The launch description's declared arguments, and the actions its OpaqueFunction returns for `arguments`."""
    description = launch_file.generate_launch_description()
    entities = description.args[0]
    declared = {e.args[0]: e.kwargs["default_value"] for e in entities if type(e).__name__ == "DeclareLaunchArgument"}
    opaque = next(e for e in entities if type(e).__name__ == "OpaqueFunction")
    context = types.SimpleNamespace(launch_configurations={**declared, **arguments})
    return declared, opaque.kwargs["function"](context)


def parameters(node) -> dict:
    """A Node's parameters with ParameterValue unwrapped; every str must be wrapped as value_type=str (launch_ros
    reads a plain str as YAML)."""
    (values,) = node.kwargs["parameters"]
    out = {}
    for key, value in values.items():
        if type(value).__name__ == "ParameterValue":
            assert value.kwargs == {"value_type": str} and isinstance(value.args[0], str), key
            value = value.args[0]
        else:
            assert not isinstance(value, str), f"{key}: a plain str"
        out[key] = value
    return out


def test_the_arguments_are_simulates_with_its_defaults(launch_file):
    declared, _ = launched(launch_file, output="/tmp/unused.mcap")
    defaults = Scenario()
    assert declared == {"profile": defaults.profile, "controller": defaults.controller, "mode": defaults.mode,
                        "duration": str(defaults.duration), "output": "", "model": "quarter"}


CASES = [{}, {"profile": "sine", "controller": "skyhook", "mode": "realtime", "duration": "2.5", "model": "half"},
         {"controller": "lqr", "duration": "1.0", "model": "full"}]


@pytest.mark.parametrize("arguments", CASES)
def test_the_nodes_are_scenario_nodes_plus_recorder_and_state_publishers(launch_file, tmp_path, arguments):
    output = str(tmp_path / "run.mcap")
    _, actions = launched(launch_file, output=output, **arguments)
    nodes = {n.kwargs["name"]: n for n in actions if type(n).__name__ == "Node"}
    model = arguments.get("model", "quarter")
    scenario = Scenario(profile=arguments.get("profile", "step"), controller=arguments.get("controller", "pid"),
                        mode=arguments.get("mode", "lockstep"), duration=float(arguments.get("duration", 10.0)),
                        sets={} if model == "quarter" else {"model": model})
    expected = scenario.nodes()
    assert sorted(nodes) == sorted(["recorder", *(s.name for s in expected), "robot_state_publisher",
                                    "road_state_publisher"])
    controllers = [s for s in expected if s.executable == "controller_node"]
    assert len(controllers) == len(scenario.corners)
    # The plant starts itself once all its /plant/joint_states readers are matched: controllers, recorder,
    # robot_state_publisher and, in realtime, the roads (they answer the state there).
    readers = len(controllers) + 2 + (len(scenario.tracks) if scenario.mode == "realtime" else 0)
    for spec in expected:
        node = nodes[spec.name]
        assert (node.kwargs["package"], node.kwargs["executable"]) == (spec.package, spec.executable)
        want = dict(spec.parameters)
        if spec.name == "plant":
            assert want["autostart"] is False   # simulate's: it sends /plant/start
            want.update(autostart=True, min_state_subscribers=readers)
        assert parameters(node) == want, spec.name
    recorder = parameters(nodes["recorder"])
    metadata = json.loads(recorder.pop("metadata_json"))
    assert recorder == {"use_sim_time": scenario.mode == "lockstep", "output": output,
                        **({} if model == "quarter" else
                           {"topics": list(contract.recorded_topic_types(scenario.corners, scenario.tracks))})}
    assert {k: json.loads(v) for k, v in metadata["quartercar.parameters.plant"].items()} == parameters(nodes["plant"])
    assert json.loads(metadata["quartercar.scenario"]["profile"]) == scenario.profile
    params = QuarterCarParameters() if model == "quarter" else VehicleParameters()
    urdf = robot_description(model, params, LoopSettings().divergence_limit)
    for name, topic in (("robot_state_publisher", contract.PLANT_JOINT_STATES),
                        ("road_state_publisher", contract.PLANT_ROAD)):
        node = nodes[name]
        assert (node.kwargs["package"], node.kwargs["executable"]) == ("robot_state_publisher",
                                                                        "robot_state_publisher")
        assert parameters(node) == {"robot_description": urdf, "use_sim_time": scenario.mode == "lockstep"}
        remaps = dict(node.kwargs["remappings"])
        assert remaps["joint_states"] == topic
        assert remaps["robot_description"] not in ("robot_description", contract.ROBOT_DESCRIPTION)
    (handler,) = [a for a in actions if type(a).__name__ == "RegisterEventHandler"]
    on_exit = handler.args[0]
    assert on_exit.kwargs["target_action"] is nodes["plant"]
    (emit,) = on_exit.kwargs["on_exit"]
    assert type(emit.kwargs["event"]).__name__ == "Shutdown"


def test_a_bad_argument_is_refused_by_the_scenarios_own_check(launch_file, tmp_path):
    with pytest.raises(ValueError, match="^controller must be one of"):
        launched(launch_file, output=str(tmp_path / "x.mcap"), controller="nope")
