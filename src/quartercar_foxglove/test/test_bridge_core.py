"""bridge_core and urdf_tf without a ROS graph: addresses, the channel table, parameter names and values, the
URDF's transforms."""
import math
import urllib.parse

import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter

from quartercar_common import contract
from quartercar_common.cdr import encode_joint_state, read_joint_state
from quartercar_foxglove import bridge_core as core
from quartercar_foxglove import urdf_tf
from quartercar_plant.description import WHEEL_RADIUS_M, quarter_car_urdf
from quartercar_plant.model import STANDARD_GRAVITY, QuarterCarParameters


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


def urdf(*joints: str, links: str = "") -> str:
    return f"<robot name='r'>{links}{''.join(joints)}</robot>"


def joint(name, kind, parent, child, xyz="0 0 0", rpy="0 0 0", axis="0 0 1", extra=""):
    return (f"<joint name='{name}' type='{kind}'><parent link='{parent}'/><child link='{child}'/>"
            f"<origin xyz='{xyz}' rpy='{rpy}'/><axis xyz='{axis}'/>{extra}</joint>")


def close(actual, expected):
    return all(math.isclose(a, e, abs_tol=1e-12) for a, e in zip(actual, expected, strict=True))


def test_a_prismatic_joint_moves_its_child_along_the_axis_from_the_origin():
    tree = urdf_tf.UrdfTree.from_urdf(urdf(joint("lift", "prismatic", "base", "top", xyz="0.1 0.2 0.3")))
    [t] = tree.transforms({"lift": 0.05})
    assert (t.parent, t.child) == ("base", "top") and tree.root == "base"
    assert close(t.translation, (0.1, 0.2, 0.35)) and t.rotation == urdf_tf.IDENTITY
    # The axis is in the joint's frame: an origin turned 90 degrees about z makes x the parent's y.
    tree = urdf_tf.UrdfTree.from_urdf(urdf(joint("slide", "prismatic", "a", "b", xyz="1 0 0",
                                                 rpy="0 0 1.5707963267948966", axis="1 0 0")))
    assert close(tree.transforms({"slide": 0.2})[0].translation, (1.0, 0.2, 0.0))


def test_a_revolute_joint_turns_its_child_about_the_axis_after_the_origin():
    tree = urdf_tf.UrdfTree.from_urdf(urdf(joint("pitch", "revolute", "a", "b", axis="0 1 0")))
    [t] = tree.transforms({"pitch": 0.1})
    assert close(t.rotation, (0.0, math.sin(0.05), 0.0, math.cos(0.05))) and t.translation == (0.0, 0.0, 0.0)
    # With an origin (1, 2, 3), yaw 90 degrees: the origin's rotation first, then the joint's, by hand:
    # (0, 0, s, c) (0, sin .05, 0, cos .05) = (-s sin .05, c sin .05, s cos .05, c cos .05), s = c = sqrt(1/2).
    tree = urdf_tf.UrdfTree.from_urdf(urdf(joint("pitch", "revolute", "a", "b", xyz="1 2 3",
                                              rpy="0 0 1.5707963267948966", axis="0 1 0")))
    [t] = tree.transforms({"pitch": 0.1})
    s = math.sqrt(0.5)
    assert close(t.rotation, (-s * math.sin(0.05), s * math.sin(0.05), s * math.cos(0.05), s * math.cos(0.05)))
    assert t.translation == (1.0, 2.0, 3.0)
    # The child's x axis: pitched 0.1 rad about y to (cos .1, 0, -sin .1), then yawed to (0, cos .1, -sin .1).
    assert close(t.apply((1.0, 0.0, 0.0)), (1.0, 2.0 + math.cos(0.1), 3.0 - math.sin(0.1)))


def test_an_origins_rpy_is_roll_then_pitch_then_yaw_about_fixed_axes():
    q = urdf_tf.rpy_quaternion(math.pi / 2, 0.0, math.pi / 2)  # Rz(90) Rx(90)
    assert close(urdf_tf.rotate(q, (0.0, 1.0, 0.0)), (0.0, 0.0, 1.0))
    assert close(urdf_tf.rotate(q, (1.0, 0.0, 0.0)), (0.0, 1.0, 0.0))
    assert close(urdf_tf.rotate(urdf_tf.rpy_quaternion(0.0, math.pi / 2, 0.0), (1.0, 0.0, 0.0)), (0.0, 0.0, -1.0))


def test_fixed_joints_once_moving_ones_with_a_position_and_mimic_joints_follow():
    tree = urdf_tf.UrdfTree.from_urdf(urdf(
        joint("mount", "fixed", "world", "base", xyz="0 0 1"),
        joint("lift", "prismatic", "base", "top"),
        joint("twin", "prismatic", "base", "shadow", extra="<mimic joint='lift' multiplier='2' offset='0.1'/>"),
        joint("spin", "continuous", "top", "wheel"),
        "<joint name='roll' type='revolute'><parent link='wheel'/><child link='hub'/></joint>",  # axis x, no origin
        links="<link name='world'/><link name='base'/>"))
    assert tree.root == "world"
    assert [(t.parent, t.child, t.translation) for t in tree.fixed_transforms()] == [("world", "base", (0, 0, 1))]
    assert [t.child for t in tree.transforms({})] == []  # nothing known: nothing published
    moved = {t.child: t for t in tree.transforms({"lift": 0.5})}
    assert sorted(moved) == ["shadow", "top"] and close(moved["shadow"].translation, (0.0, 0.0, 1.1))
    pose = tree.pose("wheel", {"lift": 0.5, "spin": math.pi})
    assert (pose.parent, pose.child) == ("world", "wheel") and close(pose.translation, (0.0, 0.0, 1.5))
    assert close(pose.apply((1.0, 0.0, 0.0)), (-1.0, 0.0, 1.5))  # half a turn about z
    hub = tree.pose("hub", {"lift": 0.5, "spin": math.pi, "roll": math.pi / 2})
    assert close(hub.apply((0.0, 1.0, 0.0)), (0.0, 0.0, 2.5))  # a quarter turn about x, then half a turn about z


@pytest.mark.parametrize("text", ["not xml", urdf("<joint name='j' type='fixed'><parent link='a'/></joint>"),
                                  urdf(joint("j", "fixed", "a", "b", xyz="1 2"))])
def test_a_broken_urdf_is_refused(text):
    with pytest.raises(ValueError):
        urdf_tf.UrdfTree.from_urdf(text)


def test_the_quarter_cars_links_sit_where_the_plants_joint_states_put_them():
    """The plant's URDF fed a /plant/joint_states and a /plant/road sample, through their CDR: each link its rest
    height above the ground plus its displacement (description.py's geometry)."""
    params = QuarterCarParameters()
    tree = urdf_tf.UrdfTree.from_urdf(quarter_car_urdf(params))
    states = read_joint_state(encode_joint_state(5_000, [contract.BODY_JOINT, contract.WHEEL_JOINT], [0.01, -0.02]))
    road = read_joint_state(encode_joint_state(4_000, [contract.ROAD_JOINT], [0.005]))
    got = {t.child: (stamp, t) for stamp, t in urdf_tf.stamped_transforms(tree, [states, road])}
    rest = {"body": WHEEL_RADIUS_M + 2 * params.sprung_mass * STANDARD_GRAVITY / params.suspension_stiffness,
            "wheel": WHEEL_RADIUS_M, "road": 0.0}
    moved = {"body": 0.01, "wheel": -0.02, "road": 0.005}
    assert tree.root == "ground" and sorted(got) == sorted(rest)
    for link, (stamp, t) in got.items():
        assert stamp == (4_000 if link == "road" else 5_000) and t.parent == "ground"
        # the URDF holds 6 significant digits
        assert t.translation == pytest.approx((0.0, 0.0, rest[link] + moved[link]), abs=1e-6)
        assert t.rotation == urdf_tf.IDENTITY


@pytest.mark.parametrize("origin, allowed", [
    (None, True), ("https://app.foxglove.dev", True), ("https://app.foxglove.dev:443", True),
    ("https://eu.foxglove.dev", True), ("http://localhost:5173", True), ("http://localhost", True),
    ("https://127.0.0.1:8443", True), ("http://[::1]:8080", True),
    ("https://foxglove.dev", False), ("http://app.foxglove.dev", False), ("https://app.foxglove.dev:8443", False),
    ("https://evilfoxglove.dev", False), ("https://app.foxglove.dev.evil.example", False),
    ("https://user@app.foxglove.dev", False), ("http://localhost.evil.example", False), ("null", False),
    ("file://", False), ("", False),
])
def test_origins_the_app_and_this_machines_pages_and_local_tools(origin, allowed):
    assert core.origin_allowed(origin, core.DEFAULT_ORIGINS) is allowed


def test_origin_patterns_add_to_the_defaults_and_are_checked():
    options = core.BridgeOptions("127.0.0.1", 8765, origins=("https://*.example.com",))
    patterns = options.parameters(use_sim_time=True)["allowed_origins"]
    assert patterns[:len(core.DEFAULT_ORIGINS)] == list(core.DEFAULT_ORIGINS)
    assert core.origin_allowed("https://studio.example.com", patterns)
    assert not core.origin_allowed("https://example.com", patterns)
    assert options.parameters(use_sim_time=True)["read_only"] is True
    assert core.origin_allowed("https://anything.example", [core.ANY_ORIGIN])
    for bad in ("app.foxglove.dev", "https://", "https://a/b", "https://*", "https://a:0", "http://[::1"):
        with pytest.raises(ValueError):
            core.parse_origin_pattern(bad)
