"""The bridge's rclpy-free part: addresses, the channel table, parameter names and values.

Spelled as foxglove_bridge (the ROS package) spells them, so that Foxglove layouts and habits carry over:

* a channel per ROS topic, schema name the ROS type (``sensor_msgs/msg/JointState``), schema encoding
  ``ros2msg`` with the complete message definition (the recorder's, :func:`quartercar_recording.schemas.
  message_definition`: the ``.msg`` text, then each dependency after a line of 80 ``=`` and ``MSG: pkg/Type``),
  message encoding ``cdr`` (the bytes as they came off the wire);
* a parameter per node parameter, named ``<fully qualified node name>.<parameter name>``
  (``/pid_controller.kp``): split at the first ``.``, since node names cannot hold one;
* doubles carry the type hint ``float64`` (JSON cannot tell 2.0 from 2), byte arrays ``byte_array``;
* ``/tf``: in :mod:`quartercar_foxglove.urdf_tf` (scipy's rotations, which the command line need not import);
* who may connect: the WebSocket handshake's Origin against patterns (:func:`origin_allowed`), enforced in front of
  the SDK's server by :mod:`quartercar_foxglove.origin_gate`.

No rclpy and no foxglove import here: the tests check this module against rcl_interfaces and the
protocol text without a ROS graph.
"""
from __future__ import annotations

import argparse
import base64
import urllib.parse
from dataclasses import dataclass, field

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


@dataclass(frozen=True)
class BridgeOptions:
    """What `--foxglove`, `--foxglove-params` and `--foxglove-origin` ask of the bridge."""
    host: str
    port: int
    writable: bool = False                    # clients may set the nodes' parameters
    origins: tuple[str, ...] = field(default=())  # allowed besides DEFAULT_ORIGINS

    def parameters(self, use_sim_time: bool) -> dict:
        """The bridge node's ROS parameters (its `-p` overrides)."""
        return {"address": self.host, "port": self.port, "use_sim_time": use_sim_time,
                "read_only": not self.writable, "allowed_origins": [*DEFAULT_ORIGINS, *self.origins]}


def add_bridge_arguments(parser, serves: str) -> None:
    """The verbs' Foxglove options (simulate, play); serves: what the bridge serves, for the help."""
    parser.add_argument("--foxglove", type=address_argument, metavar="[HOST:]PORT",
                        help=f"serve {serves} live to Foxglove on ws://HOST:PORT (HOST default 127.0.0.1): every "
                             "topic, sim time and the nodes' parameters, read-only (docs/foxglove.md)")
    parser.add_argument("--foxglove-params", action="store_true",
                        help="let Foxglove clients change the nodes' parameters (gains, the active controller) "
                             "while the loop runs")
    parser.add_argument("--foxglove-origin", action="append", default=[], type=origin_argument, metavar="ORIGIN",
                        help="also accept browser clients from this origin, e.g. https://studio.example.com or "
                             "https://*.example.com (repeatable; always accepted: local tools, which send none, "
                             f"and {', '.join(DEFAULT_ORIGINS[:2])}, http(s)://localhost and 127.0.0.1)")


def bridge_options(args) -> BridgeOptions | None:
    """The verb's BridgeOptions, None without --foxglove."""
    if not args.foxglove:
        if args.foxglove_params or args.foxglove_origin:
            raise ValueError("--foxglove-params and --foxglove-origin go with --foxglove [HOST:]PORT")
        return None
    return BridgeOptions(*args.foxglove, writable=args.foxglove_params, origins=tuple(args.foxglove_origin))


# --- who may connect ---------------------------------------------------------------------------------
# A browser sends the page's origin with every WebSocket handshake; a local tool sends none. These are the
# Foxglove app's and pages served from this machine (any port).
DEFAULT_ORIGINS = ("https://app.foxglove.dev", "https://*.foxglove.dev", "http://localhost:*",
                   "https://localhost:*", "http://127.0.0.1:*", "https://127.0.0.1:*", "http://[::1]:*",
                   "https://[::1]:*")
_DEFAULT_PORTS = {"http": "80", "https": "443"}
ANY_ORIGIN = "*"


def _split_origin(text: str, pattern: bool) -> tuple[str, str, str]:
    """'https://Host:8080' -> ('https', 'host', '8080'); a pattern may have a host '*.domain' and the port '*'.
    ValueError for anything else (a path, a user, no scheme)."""
    scheme, sep, rest = text.strip().partition("://")
    if not sep or not scheme.isascii() or not scheme.isalpha() or not rest or any(c in rest for c in "/?#@ "):
        raise ValueError(f"{text!r} is not an origin: SCHEME://HOST[:PORT], e.g. https://app.foxglove.dev")
    if rest.startswith("["):
        end = rest.find("]")
        host, after = rest[:end + 1], rest[end + 1:]
        if end < 0 or (after and not after.startswith(":")):
            raise ValueError(f"{text!r}: an IPv6 host goes in brackets, e.g. http://[::1]:8080")
        port = after[1:]
    else:
        host, _, port = rest.partition(":")
    name = host[2:] if pattern and host.startswith("*.") else host
    port_ok = not port or (pattern and port == "*") or (port.isdigit() and 0 < int(port) < 65536)
    if not name or "*" in name or not port_ok:
        raise ValueError(f"{text!r} is not an origin{' pattern' if pattern else ''}: SCHEME://HOST[:PORT]"
                         f"{' (HOST may be *.DOMAIN, PORT *)' if pattern else ''}")
    return scheme.lower(), host.lower(), port


def parse_origin_pattern(text: str) -> str:
    """The pattern as given, checked: ``*`` (any origin), or SCHEME://HOST[:PORT] with HOST ``*.DOMAIN`` for its
    subdomains and PORT ``*`` for any port (no port: the scheme's default)."""
    if text.strip() != ANY_ORIGIN:
        _split_origin(text, pattern=True)
    return text.strip()


def origin_argument(text: str) -> str:
    """parse_origin_pattern for argparse's type=."""
    try:
        return parse_origin_pattern(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def origin_allowed(origin: str | None, patterns) -> bool:
    """A handshake's Origin header (None: none sent, a local tool) against the patterns."""
    if origin is None:
        return True
    try:
        scheme, host, port = _split_origin(origin, pattern=False)
    except ValueError:
        return False  # 'null' (a sandboxed or file page), or garbage
    port = port or _DEFAULT_PORTS.get(scheme, "")
    for pattern in patterns:
        if pattern.strip() == ANY_ORIGIN:
            return True
        p_scheme, p_host, p_port = _split_origin(pattern, pattern=True)
        host_matches = host.endswith(p_host[1:]) if p_host.startswith("*.") else host == p_host
        port_matches = p_port == "*" or (p_port or _DEFAULT_PORTS.get(p_scheme, "")) == port
        if scheme == p_scheme and host_matches and port_matches:
            return True
    return False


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
