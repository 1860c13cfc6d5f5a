"""bridge_core without a ROS graph: addresses, the channel table, parameter names and values."""
import urllib.parse

import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter

from quartercar_common import contract
from quartercar_foxglove import bridge_core as core


@pytest.mark.parametrize("text, expected", [
    ("8765", ("127.0.0.1", 8765)), ("0", ("127.0.0.1", 0)), ("0.0.0.0:9000", ("0.0.0.0", 9000)),
    ("localhost:1", ("localhost", 1)), ("[::1]:8765", ("::1", 8765)), (":8765", ("127.0.0.1", 8765)),
])
def test_addresses_are_host_and_port_with_loopback_by_default(text, expected):
    assert core.parse_address(text) == expected


@pytest.mark.parametrize("text", ["", "port", "65536", "-1", "::1:8765", "host:"])
def test_bad_addresses_are_refused(text):
    with pytest.raises(ValueError):
        core.parse_address(text)


def test_the_connect_line_names_the_url_and_a_link_that_opens_it():
    line = core.connect_line("0.0.0.0", 8765)
    assert line.startswith("foxglove: ws://127.0.0.1:8765 ")
    link = next(word for word in line.split() if word.startswith("https://app.foxglove.dev/"))
    query = urllib.parse.parse_qs(urllib.parse.urlparse(link.rstrip(";")).query)
    assert query == {"ds": ["foxglove-websocket"], "ds.url": ["ws://127.0.0.1:8765"]}
    assert core.ws_url("::1", 1) == "ws://[::1]:1"


def test_parameter_type_numbers_are_rcl_interfaces():
    assert (core.NOT_SET, core.BOOL, core.INTEGER, core.DOUBLE, core.STRING, core.BYTE_ARRAY, core.BOOL_ARRAY,
            core.INTEGER_ARRAY, core.DOUBLE_ARRAY, core.STRING_ARRAY) == (
        ParameterType.PARAMETER_NOT_SET, ParameterType.PARAMETER_BOOL, ParameterType.PARAMETER_INTEGER,
        ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_STRING, ParameterType.PARAMETER_BYTE_ARRAY,
        ParameterType.PARAMETER_BOOL_ARRAY, ParameterType.PARAMETER_INTEGER_ARRAY,
        ParameterType.PARAMETER_DOUBLE_ARRAY, ParameterType.PARAMETER_STRING_ARRAY)


@pytest.mark.parametrize("value", [True, 3, 2.0, "body", [b"\x00", b"\x07"], [True, False], [1, 2], [1.0, 2.5],
                                   ["a", "b"]])
def test_every_ros_parameter_value_goes_to_the_client_and_back_unchanged(value):
    ros = Parameter("p", value=value).get_parameter_value()  # rclpy's typing of the value
    expected = [b[0] for b in ros.byte_array_value] if ros.type == ParameterType.PARAMETER_BYTE_ARRAY else value
    assert core.to_ros(*core.to_foxglove(ros.type, value)) == (ros.type, expected)


def test_doubles_carry_their_hint_and_whole_numbers_keep_the_parameters_type():
    assert core.to_foxglove(core.DOUBLE, 2044) == (2044.0, "float64")
    assert core.to_ros(1500) == (core.INTEGER, 1500)
    assert core.to_ros(1500, current=core.DOUBLE) == (core.DOUBLE, 1500.0)  # the Parameters panel's 1500
    assert core.to_ros(1500, "float64") == (core.DOUBLE, 1500.0)
    assert core.to_ros([1, 2], current=core.DOUBLE_ARRAY) == (core.DOUBLE_ARRAY, [1.0, 2.0])
    assert core.to_ros("AAc=", "byte_array") == (core.BYTE_ARRAY, [0, 7])  # base64, the protocol's form
    assert core.to_ros(None) == (core.NOT_SET, None)
    with pytest.raises(ValueError):
        core.to_ros({"a": 1})
    with pytest.raises(ValueError):
        core.to_ros([1, "a"])


def test_parameter_names_are_the_fully_qualified_node_then_the_parameter():
    assert core.full_name(core.node_fqn("/", "pid_controller"), "kp") == "/pid_controller.kp"
    assert core.node_fqn("/car/", "plant") == "/car/plant"
    assert core.split_name("/plant.actuator.bandwidth") == ("/plant", "actuator.bandwidth")
    assert core.group_by_node(["/a.x", "/b.y", "/a.z", "no_node"]) == {"/a": ["x", "z"], "/b": ["y"]}
    for bad in ("kp", "/plant", "/plant.", "plant.kp"):
        with pytest.raises(ValueError):
            core.split_name(bad)


def test_the_channel_table_takes_every_visible_topic_with_a_definition():
    missing = []
    table = core.channel_table([(contract.PLANT_JOINT_STATES, ["sensor_msgs/msg/JointState"]),
                                ("/_hidden", ["std_msgs/msg/String"]), ("/nothing", []),
                                ("/odd", ["no_such_msgs/msg/Thing"]), (contract.CLOCK, ["rosgraph_msgs/msg/Clock"])],
                               on_error=lambda topic, *_: missing.append(topic))
    assert sorted(table) == [contract.CLOCK, contract.PLANT_JOINT_STATES] and missing == ["/odd"]
    spec = table[contract.PLANT_JOINT_STATES]
    assert (spec.schema_name, spec.encoding, spec.schema_encoding) == ("sensor_msgs/msg/JointState", "cdr", "ros2msg")
    assert "\nMSG: std_msgs/Header\n" in spec.schema


def test_latched_only_when_every_publisher_is():
    assert core.stream_or_latched(["transient_local"]) == "latched"
    assert core.stream_or_latched(["transient_local", "volatile"]) == "stream"
    assert core.stream_or_latched([]) == "stream"
