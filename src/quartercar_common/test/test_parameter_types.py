"""A declared parameter keeps its type: an integer for a double is that number as a double (at start-up and in a
set), any other type is refused in rclpy's words (node_support.declare_settings)."""
from __future__ import annotations

from dataclasses import dataclass

import pytest
import rclpy
from rclpy.parameter import Parameter

from quartercar_common.node_support import declare_settings
from quartercar_common.settings import Settings, setting


@dataclass(frozen=True)
class Gains(Settings):
    gain: float = setting(1.0, "N/m", minimum=0.0)
    count: int = setting(3)
    mode: str = setting("fast", choices=("fast", "slow"))


@pytest.fixture
def node():
    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    made = rclpy.create_node("typing_probe", context=context, start_parameter_services=False,
                             cli_args=["--ros-args", "-p", "gain:=300"])
    try:
        yield made
    finally:
        made.destroy_node()
        rclpy.shutdown(context=context)


def test_an_integer_for_a_double_is_a_double_and_other_types_are_refused(node):
    values = declare_settings(node, Gains)
    assert values == {"gain": 300.0, "count": 3, "mode": "fast"} and type(values["gain"]) is float
    assert node.get_parameter("gain").type_ == Parameter.Type.DOUBLE

    [result] = node.set_parameters([Parameter("gain", value=2500)])
    assert result.successful, result.reason
    assert (node.get_parameter("gain").type_, node.get_parameter("gain").value) == (Parameter.Type.DOUBLE, 2500.0)

    refusals = {("gain", "stiff"): ("DOUBLE", "STRING"), ("gain", True): ("DOUBLE", "BOOL"),
                ("count", 2.0): ("INTEGER", "DOUBLE"), ("mode", 1): ("STRING", "INTEGER")}
    for (name, value), (declared, given) in refusals.items():
        [result] = node.set_parameters([Parameter(name, value=value)])
        assert (result.successful, result.reason) == (
            False, f"Wrong parameter type, expected 'Type.{declared}' got 'Type.{given}'"), (name, value)
    assert [node.get_parameter(n).value for n in ("gain", "count", "mode")] == [2500.0, 3, "fast"]
