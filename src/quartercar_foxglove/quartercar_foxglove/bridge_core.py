"""The bridge's rclpy-free part: addresses, the channel table, parameter names and values.

Spelled as foxglove_bridge (the ROS package) spells them, so that Foxglove layouts and habits carry over:

* a channel per ROS topic, schema name the ROS type (``sensor_msgs/msg/JointState``), schema encoding
  ``ros2msg`` with the complete message definition (the recorder's, :func:`quartercar_recording.schemas.
  message_definition`: the ``.msg`` text, then each dependency after a line of 80 ``=`` and ``MSG: pkg/Type``),
  message encoding ``cdr`` (the bytes as they came off the wire);
* a parameter per node parameter, named ``<fully qualified node name>.<parameter name>``
  (``/pid_controller.kp``): split at the first ``.``, since node names cannot hold one;
* doubles carry the type hint ``float64`` (JSON cannot tell 2.0 from 2), byte arrays ``byte_array``;
* ``/tf``: what robot_state_publisher would publish for /robot_description fed the joint positions, each
  joint's transform parent link -> child link (:class:`UrdfTree`, the URDF's forward kinematics).

No rclpy and no foxglove import here: the tests check this module against rcl_interfaces, the
protocol text and hand-computed transforms without a ROS graph.
"""
from __future__ import annotations

import argparse
import base64
import urllib.parse
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from quartercar_recording import schemas

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
NODE_NAME = "foxglove_bridge"  # as `ros2 run foxglove_bridge foxglove_bridge` names its node
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
PARAM_SEP = "."

# rcl_interfaces/msg/ParameterType (the tests compare them with the message's constants)
NOT_SET, BOOL, INTEGER, DOUBLE, STRING, BYTE_ARRAY, BOOL_ARRAY, INTEGER_ARRAY, DOUBLE_ARRAY, STRING_ARRAY = range(10)
# Foxglove's type hints (ws-protocol Parameter.type)
HINT_FLOAT64, HINT_FLOAT64_ARRAY, HINT_BYTE_ARRAY = "float64", "float64_array", "byte_array"


# --- where to serve -----------------------------------------------------------------------------
def parse_address(text: str, default_host: str = DEFAULT_HOST) -> tuple[str, int]:
    """``[HOST:]PORT`` -> (host, port): ``8765``, ``0.0.0.0:8765``, ``[::1]:8765``; port 0 takes a free one.

    >>> parse_address("8765"), parse_address("0.0.0.0:9000"), parse_address("[::1]:1")
    (('127.0.0.1', 8765), ('0.0.0.0', 9000), ('::1', 1))
    """
    text = text.strip()
    host, sep, port_text = text.rpartition(":")
    if not sep:
        host, port_text = default_host, text
    elif host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    elif ":" in host:
        raise ValueError(f"{text!r}: write an IPv6 host in brackets, e.g. [::1]:{port_text}")
    if not port_text.isdigit() or not 0 <= int(port_text) <= 65535:
        raise ValueError(f"{text!r}: the port must be an integer 0..65535")
    return host or default_host, int(port_text)


def address_argument(text: str) -> tuple[str, int]:
    """parse_address for argparse's type=."""
    try:
        return parse_address(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def ws_url(host: str, port: int) -> str:
    """The URL a client on this host connects to (a wildcard bind is reached through loopback)."""
    host = "127.0.0.1" if host in ("", "0.0.0.0") else "::1" if host == "::" else host
    return f"ws://[{host}]:{port}" if ":" in host else f"ws://{host}:{port}"


def connect_line(host: str, port: int, layout: str = "docs/foxglove-layout.json") -> str:
    """The one line a verb prints: where to connect and how to open it in Foxglove."""
    url = ws_url(host, port)
    app = "https://app.foxglove.dev/?ds=foxglove-websocket&ds.url=" + urllib.parse.quote(url, safe="")
    return (f"foxglove: {url} (Foxglove: Open connection > Foxglove WebSocket > {url}, or {app}; "
            f"layout {layout})")


def bridge_parameters(host: str, port: int, use_sim_time: bool) -> dict:
    """The bridge node's ROS parameters for a run (its `-p` overrides)."""
    return {"address": host, "port": port, "use_sim_time": use_sim_time}


# --- channels ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ChannelSpec:
    """One advertised channel: a ROS topic and how its messages are described to the client."""
    topic: str
    schema_name: str   # the ROS type as the graph reports it: pkg/msg/Type
    schema: str        # the complete ros2msg definition
    encoding: str = MESSAGE_ENCODING
    schema_encoding: str = SCHEMA_ENCODING


def is_hidden(name: str) -> bool:
    """A hidden topic or service (a path segment starting with '_'), which ROS tools leave out by default."""
    return name.startswith("_") or "/_" in name


def channel_spec(topic: str, type_name: str, cache: dict[str, str] | None = None) -> ChannelSpec:
    """The channel of one topic; SchemaError when its type's .msg files are not installed."""
    name = schemas.normalize_type_name(type_name)
    return ChannelSpec(topic, name, schemas.message_definition(name, cache))


def channel_table(topics_and_types, include_hidden: bool = False, cache: dict[str, str] | None = None,
                  on_error=None) -> dict[str, ChannelSpec]:
    """{topic: ChannelSpec} for [(topic, [types])] as rclpy's get_topic_names_and_types gives them.

    A topic with more than one type (a misconfigured graph) takes the first, as foxglove_bridge does; one whose
    definition is not installed is left out (on_error(topic, type, error) says so)."""
    table = {}
    for topic, types in topics_and_types:
        if not types or (is_hidden(topic) and not include_hidden):
            continue
        try:
            table[topic] = channel_spec(topic, types[0], cache)
        except schemas.SchemaError as error:
            if on_error is not None:
                on_error(topic, types[0], error)
    return table


def stream_or_latched(publisher_durabilities: list[str]) -> str:
    """'latched' when every publisher of a topic is TRANSIENT_LOCAL (the bridge then asks for the history:
    /robot_description, /plant/events), else 'stream' (best effort: no acknowledgements, so the loop's
    RELIABLE writers never wait for the bridge)."""
    if publisher_durabilities and all(d == "transient_local" for d in publisher_durabilities):
        return "latched"
    return "stream"


# --- parameters -----------------------------------------------------------------------------------
def node_fqn(namespace: str, name: str) -> str:
    """('/', 'plant') -> '/plant'; ('/car', 'plant') -> '/car/plant'."""
    return namespace.rstrip("/") + "/" + name


def full_name(node: str, parameter: str) -> str:
    """'/pid_controller', 'kp' -> '/pid_controller.kp'."""
    return node + PARAM_SEP + parameter


def split_name(name: str) -> tuple[str, str]:
    """'/pid_controller.kp' -> ('/pid_controller', 'kp'); a nested 'a.b' stays whole after the node.
    ValueError for a name without a node part."""
    node, sep, parameter = name.partition(PARAM_SEP)
    if not sep or not node.startswith("/") or not parameter:
        raise ValueError(f"{name!r} is not a parameter name of the form /node.parameter")
    return node, parameter


def group_by_node(names) -> dict[str, list[str]]:
    """{node: [parameter, ...]} of full names, in the order given; names not of the form are skipped."""
    grouped: dict[str, list[str]] = {}
    for name in names:
        try:
            node, parameter = split_name(name)
        except ValueError:
            continue
        grouped.setdefault(node, []).append(parameter)
    return grouped


def to_foxglove(ros_type: int, value) -> tuple[object, str | None]:
    """A ROS parameter value (type, Python value) -> (value, type hint) for the client; (None, None) when unset.

    A byte array comes as bytes with the hint byte_array (the SDK sends it as base64 text)."""
    if ros_type == NOT_SET:
        return None, None
    if ros_type == DOUBLE:
        return float(value), HINT_FLOAT64
    if ros_type == DOUBLE_ARRAY:
        return [float(v) for v in value], HINT_FLOAT64_ARRAY
    if ros_type == BYTE_ARRAY:
        return bytes(_byte(v) for v in value), HINT_BYTE_ARRAY
    if ros_type in (BOOL_ARRAY, INTEGER_ARRAY, STRING_ARRAY):
        return list(value), None
    if ros_type in (BOOL, INTEGER, STRING):
        return value, None
    raise ValueError(f"unknown ROS parameter type {ros_type}")


def _byte(v) -> int:
    return v[0] if isinstance(v, (bytes, bytearray)) else int(v)


def to_ros(value, hint: str | None = None, current: int | None = None) -> tuple[int, object]:
    """A value from the client -> (ROS type, Python value).

    The hint decides first (float64: 2 is 2.0); then the parameter's current type, where known: Foxglove's
    Parameters panel sends 2044 for a double that reads 2044.0, and a node whose parameter is typed would refuse
    an integer. ValueError for what ROS cannot hold (a dict, a mixed array)."""
    if value is None:
        return NOT_SET, None
    if hint == HINT_BYTE_ARRAY:
        data = base64.b64decode(value) if isinstance(value, str) else bytes(value)
        return BYTE_ARRAY, list(data)
    if isinstance(value, bool):
        return BOOL, value
    if isinstance(value, (int, float)):
        if hint == HINT_FLOAT64 or isinstance(value, float) or current == DOUBLE:
            return DOUBLE, float(value)
        return INTEGER, int(value)
    if isinstance(value, str):
        return STRING, value
    if isinstance(value, bytes):
        return BYTE_ARRAY, list(value)
    if isinstance(value, list):
        if hint == HINT_FLOAT64_ARRAY or current == DOUBLE_ARRAY:
            if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
                return DOUBLE_ARRAY, [float(v) for v in value]
        kinds = {type(v) for v in value}
        if not value:  # no element says what it is: the current type, else a string array
            return (current if current in (BOOL_ARRAY, INTEGER_ARRAY, DOUBLE_ARRAY, STRING_ARRAY)
                    else STRING_ARRAY), []
        if kinds == {bool}:
            return BOOL_ARRAY, list(value)
        if kinds == {int}:
            return INTEGER_ARRAY, list(value)
        if kinds <= {int, float}:
            return DOUBLE_ARRAY, [float(v) for v in value]
        if kinds == {str}:
            return STRING_ARRAY, list(value)
        raise ValueError(f"a ROS parameter array holds one type, got {sorted(k.__name__ for k in kinds)}")
    raise ValueError(f"a ROS parameter cannot hold a {type(value).__name__}")


# --- transforms: the URDF's forward kinematics, as robot_state_publisher computes them -------------------
MOVING_JOINTS = ("prismatic", "revolute", "continuous")
# kdl_parser (robot_state_publisher's) turns the multi-axis joints into fixed ones as well
FIXED_JOINTS = ("fixed", "floating", "planar")
IDENTITY = (0.0, 0.0, 0.0, 1.0)


def quaternion_multiply(a, b) -> tuple[float, float, float, float]:
    """The Hamilton product a b of quaternions (x, y, z, w): rotate by b, then by a."""
    return tuple((Rotation.from_quat(a) * Rotation.from_quat(b)).as_quat())


def axis_angle_quaternion(axis, angle: float) -> tuple[float, float, float, float]:
    """The rotation by angle (rad) about axis (any length but 0) as a quaternion (x, y, z, w)."""
    axis = np.asarray(axis, dtype=float)
    return tuple(Rotation.from_rotvec(axis / np.linalg.norm(axis) * angle).as_quat())


def rpy_quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """A URDF origin's rpy: roll about x, then pitch about y, then yaw about z, all about the parent's fixed
    axes (R = Rz(yaw) Ry(pitch) Rx(roll); scipy's extrinsic "xyz")."""
    return tuple(Rotation.from_euler("xyz", (roll, pitch, yaw)).as_quat())


def rotate(q, v) -> tuple[float, float, float]:
    """The vector v (x, y, z) rotated by the unit quaternion q (x, y, z, w)."""
    return tuple(Rotation.from_quat(q).apply(v))


@dataclass(frozen=True)
class Transform:
    """Where the child frame is in the parent frame: a point p of the child is rotation p + translation in the
    parent (FrameTransform's and geometry_msgs/Transform's sense). Angles in rad, lengths in m."""
    parent: str
    child: str
    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[float, float, float, float] = IDENTITY  # x, y, z, w

    def apply(self, point) -> tuple[float, float, float]:
        """A point of the child frame in the parent frame."""
        turned = rotate(self.rotation, point)
        return tuple(t + p for t, p in zip(self.translation, turned))

    def then(self, inner: Transform) -> Transform:
        """self (a -> b) composed with inner (b -> c): a -> c."""
        return Transform(self.parent, inner.child, self.apply(inner.translation),
                         quaternion_multiply(self.rotation, inner.rotation))


@dataclass(frozen=True)
class UrdfJoint:
    """One URDF joint: its type, links, origin (xyz in m, rpy in rad) and axis (in the joint's frame)."""
    name: str
    kind: str
    parent: str
    child: str
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)  # the URDF default
    mimic: tuple[str, float, float] | None = None       # (joint, multiplier, offset): q = m q_joint + offset

    def transform(self, position: float = 0.0) -> Transform:
        """parent -> child at this joint position (m or rad): origin, then the motion along or about the axis."""
        origin = rpy_quaternion(*self.rpy)
        if self.kind == "prismatic":
            shift = rotate(origin, tuple(a * position for a in self.axis))
            return Transform(self.parent, self.child, tuple(x + d for x, d in zip(self.xyz, shift)), origin)
        if self.kind in ("revolute", "continuous"):
            turn = axis_angle_quaternion(self.axis, position)
            return Transform(self.parent, self.child, self.xyz, quaternion_multiply(origin, turn))
        return Transform(self.parent, self.child, self.xyz, origin)


def _floats(element, attribute: str, default: tuple[float, float, float]) -> tuple[float, float, float]:
    text = element.get(attribute) if element is not None else None
    if text is None:
        return default
    values = tuple(float(v) for v in text.split())
    if len(values) != 3:
        raise ValueError(f"{attribute}={text!r}: three numbers expected")
    return values


class UrdfTree:
    """A URDF's joints, parsed once, and the transforms a robot_state_publisher would publish for it."""

    def __init__(self, joints: list[UrdfJoint], links: list[str] = ()):
        self.joints = {j.name: j for j in joints}
        self._by_child = {j.child: j for j in joints}
        # the link no joint moves: the first such link, else the first joint's parent
        candidates = [*links, *(j.parent for j in joints)]
        self.root = next((link for link in candidates if link not in self._by_child), "")
        self.moving = [j for j in joints if j.kind in MOVING_JOINTS]

    @classmethod
    def from_urdf(cls, text: str) -> UrdfTree:
        """Parse URDF XML text; ValueError when it is not XML, or a joint lacks its links or has a bad origin."""
        try:
            robot = ET.fromstring(text)
        except ET.ParseError as error:
            raise ValueError(f"not a URDF: {error}") from None
        joints = []
        for element in robot.iter("joint"):
            name, kind = element.get("name", ""), element.get("type", "")
            parent, child = element.find("parent"), element.find("child")
            if parent is None or child is None or not parent.get("link") or not child.get("link"):
                raise ValueError(f"joint {name!r}: a parent and a child link are required")
            origin, mimic = element.find("origin"), element.find("mimic")
            joints.append(UrdfJoint(
                name, kind, parent.get("link"), child.get("link"), _floats(origin, "xyz", (0.0, 0.0, 0.0)),
                _floats(origin, "rpy", (0.0, 0.0, 0.0)), _floats(element.find("axis"), "xyz", (1.0, 0.0, 0.0)),
                None if mimic is None else (mimic.get("joint", ""), float(mimic.get("multiplier", 1.0)),
                                            float(mimic.get("offset", 0.0)))))
        return cls(joints, [link.get("name", "") for link in robot.iter("link")])

    @staticmethod
    def position(joint: UrdfJoint, positions: Mapping[str, float]) -> float | None:
        """The joint's position from positions (by joint name), a mimic joint's from the joint it follows."""
        if joint.name in positions:
            return positions[joint.name]
        if joint.mimic is not None and joint.mimic[0] in positions:
            followed, multiplier, offset = joint.mimic
            return multiplier * positions[followed] + offset
        return None

    def fixed_transforms(self) -> list[Transform]:
        """The joints that never move (robot_state_publisher's /tf_static)."""
        return [j.transform() for j in self.joints.values() if j.kind in FIXED_JOINTS]

    def transforms(self, positions: Mapping[str, float]) -> list[Transform]:
        """Each moving joint's transform at the positions given, in the URDF's order; a joint without a position
        is left out, as robot_state_publisher leaves it out."""
        out = []
        for joint in self.moving:
            q = self.position(joint, positions)
            if q is not None:
                out.append(joint.transform(q))
        return out

    def pose(self, link: str, positions: Mapping[str, float]) -> Transform:
        """root -> link: the joints from the root down to the link composed, a moving joint without a position at
        0. KeyError for a link that is not in the tree, ValueError for a chain that loops."""
        chain = []
        while link != self.root:
            joint = self._by_child[link]
            chain.append(joint)
            link = joint.parent
            if len(chain) > len(self.joints):
                raise ValueError(f"the joints above {chain[0].child!r} form a loop")
        pose = Transform(self.root, self.root)
        for joint in reversed(chain):
            q = self.position(joint, positions) if joint.kind in MOVING_JOINTS else None
            pose = pose.then(joint.transform(q or 0.0))
        return pose


def stamped_transforms(tree: UrdfTree, samples) -> list[tuple[int, Transform]]:
    """(stamp in ns, transform) of the joints each sample names, at the sample's stamp: a sample starts
    (stamp_ns, names, positions), as JointStateFields does; a joint named twice takes the later sample's."""
    by_child: dict[str, tuple[int, Transform]] = {}
    for sample in samples:
        for transform in tree.transforms(dict(zip(sample[1], sample[2]))):
            by_child[transform.child] = (sample[0], transform)
    return list(by_child.values())
