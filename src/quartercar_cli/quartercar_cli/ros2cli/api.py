"""Graph, message and parameter logic behind the `ros2` node/topic/param verbs.

No printing and no argument parsing here (the verb modules do that); problems
are raised as CliError with the one-line message the user sees.
"""
from __future__ import annotations

import array
import importlib
import os
import sys
import time
from collections import OrderedDict
from collections.abc import Callable, Iterable
from typing import Any

import numpy
import rclpy
import rosidl_parser.definition as idl
import yaml
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter as RclpyParameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSPresetProfiles, QoSProfile, ReliabilityPolicy

from quartercar_cli.ros2cli import CliError
from quartercar_common.discovery import discovery_defaults

HIDDEN_PREFIX = "_"
# Measured here (Fast DDS, LOCALHOST): another process is usually discovered
# within 0.25 s, but one time in five only after 1.5-3.5 s.
DISCOVERY_MIN = 2.0     # s: look at the graph at least this long ...
DISCOVERY_QUIET = 0.5   # s: ... then answer once it has not changed for this long ...
DISCOVERY_MAX = 3.0     # s: ... and in any case after this long
POLL = 0.05             # s


# --------------------------------------------------------------------------
# The command's own node
# --------------------------------------------------------------------------
class CliNode:
    """A hidden node plus an executor, for one command; use as a context manager.

    rclpy's default signal handling is kept: Ctrl-C raises KeyboardInterrupt
    out of spin_once, which the verb wrapper turns into a quiet exit.
    """

    def __init__(self, node_name: str | None = None, use_sim_time: bool = False):
        self.context = rclpy.Context()
        discovery_defaults()  # as the nodes: localhost only, announced every 0.5 s
        rclpy.init(args=[], context=self.context)
        name = node_name or f"{HIDDEN_PREFIX}ros2cli_{os.getpid()}"
        try:
            self.node = rclpy.create_node(name, context=self.context, start_parameter_services=False)
        except Exception as error:  # invalid --node-name
            rclpy.try_shutdown(context=self.context)
            raise CliError(f"Invalid node name '{name}': {str(error).splitlines()[0]}") from None
        if use_sim_time:
            self.node.set_parameters([RclpyParameter("use_sim_time", value=True)])
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.started = time.monotonic()

    def __enter__(self) -> CliNode:
        return self

    def __exit__(self, *_exc) -> None:
        try:
            self.executor.shutdown(timeout_sec=0.1)
            self.node.destroy_node()
        finally:
            rclpy.try_shutdown(context=self.context)

    def ok(self) -> bool:
        return self.context.ok()

    def spin_once(self, timeout: float = 0.1) -> None:
        self.executor.spin_once(timeout_sec=timeout)

    def spin_for(self, duration: float) -> None:
        end = time.monotonic() + duration
        while self.ok() and (left := end - time.monotonic()) > 0:
            self.spin_once(min(left, 0.1))

    def spin_until(self, done: Callable[[], bool], timeout: float | None = None) -> bool:
        """Spin until done() or the timeout (None: forever); return done()."""
        end = None if timeout is None else time.monotonic() + timeout
        while self.ok() and not done():
            if end is not None and time.monotonic() >= end:
                break
            self.spin_once(POLL if end is None else max(0.0, min(POLL, end - time.monotonic())))
        return done()

    def spin_until_future(self, future, timeout: float | None = None):
        self.spin_until(future.done, timeout)
        if not future.done():
            raise CliError("Timed out waiting for the service response")
        if future.exception() is not None:
            raise CliError(f"Exception while calling service: {future.exception()}")
        return future.result()

    # ---------------------------------------------------------------- graph
    def _graph_signature(self):
        return (tuple(sorted(self.node.get_node_names_and_namespaces())),
                tuple(sorted((n, tuple(t)) for n, t in self.node.get_topic_names_and_types())))

    def discover(self, spin_time: float | None = None) -> None:
        """Wait for DDS discovery: a fixed spin_time if given, else until the graph is quiet.

        ros2cli without its daemon spins a fixed 0.5 s, which often misses
        nodes here; waiting for a quiet graph (at least 2 s, at most 3 s)
        finds them nearly always. There is no daemon to remember the graph.
        """
        if spin_time is not None:
            self.spin_for(max(0.0, spin_time - (time.monotonic() - self.started)))
            return
        last, changed = self._graph_signature(), time.monotonic()
        while self.ok():
            now = time.monotonic()
            elapsed = now - self.started
            if elapsed >= DISCOVERY_MAX or (elapsed >= DISCOVERY_MIN and now - changed >= DISCOVERY_QUIET):
                return
            self.spin_once(POLL)
            signature = self._graph_signature()
            if signature != last:
                last, changed = signature, time.monotonic()

    def node_names(self, include_hidden: bool = False) -> list[str]:
        names = [fully_qualified(name, namespace)
                 for name, namespace in self.node.get_node_names_and_namespaces()]
        return sorted(n for n in names if include_hidden or not is_hidden(n))

    def wait_for_node(self, node_name: str, timeout: float, include_hidden: bool = True) -> bool:
        return self.spin_until(lambda: node_name in self.node_names(include_hidden), timeout)

    def topic_names_and_types(self, include_hidden: bool = False) -> list[tuple[str, list[str]]]:
        return sorted((name, sorted(types)) for name, types in self.node.get_topic_names_and_types()
                      if include_hidden or not is_hidden(name))

    def topic_types(self, topic: str) -> list[str]:
        return dict(self.node.get_topic_names_and_types()).get(topic, [])


def fully_qualified(name: str, namespace: str) -> str:
    return namespace.rstrip("/") + "/" + name


def is_hidden(name: str) -> bool:
    """ros2cli's rule: any token of the name starting with '_'."""
    return any(token.startswith(HIDDEN_PREFIX) for token in name.split("/"))


def absolute_name(name: str) -> str:
    return name if name.startswith("/") else "/" + name


def expand_topic(node: CliNode, topic: str) -> str:
    from rclpy.expand_topic_name import expand_topic_name
    from rclpy.validate_full_topic_name import validate_full_topic_name
    try:
        expanded = expand_topic_name(topic, node.node.get_name(), node.node.get_namespace())
        validate_full_topic_name(expanded)
    except Exception as error:  # InvalidTopicNameException, ValueError
        reason = str(error).splitlines()[0].split(", at /")[0]
        raise CliError(f"Invalid topic name '{topic}': {reason}") from None
    return expanded


# --------------------------------------------------------------------------
# Message types
# --------------------------------------------------------------------------
def get_message_class(type_name: str):
    """'pkg/msg/Name' (or 'pkg/Name') -> the generated Python class."""
    parts = type_name.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts) or parts[1] != "msg":
        raise CliError(f"The passed message type is invalid: '{type_name}' "
                       "(expected package/msg/Name, e.g. std_msgs/msg/Float64)")
    package, _, name = parts
    try:
        module = importlib.import_module(f"{package}.msg")
    except ImportError:
        raise CliError(f"The passed message type is invalid: '{type_name}' "
                       f"(package '{package}' has no messages here)") from None
    cls = getattr(module, name, None)
    if cls is None or not hasattr(cls, "get_fields_and_field_types"):
        raise CliError(f"The passed message type is invalid: '{type_name}' "
                       f"(no message '{name}' in package '{package}')") from None
    return cls


def type_string(msg_or_class) -> str:
    cls = msg_or_class if isinstance(msg_or_class, type) else type(msg_or_class)
    package = cls.__module__.split(".")[0]
    return f"{package}/msg/{cls.__name__}"


def _class_of(namespaced: idl.NamespacedType):
    module = importlib.import_module(".".join(namespaced.namespaces))
    return getattr(module, namespaced.name)


def _fields(msg) -> Iterable[tuple[str, Any]]:
    return zip(msg.get_fields_and_field_types().keys(), msg.SLOT_TYPES)


# ---------------------------------------------------------------- to YAML / CSV
class _Dumper(yaml.SafeDumper):
    """Dumps OrderedDict as a plain mapping in insertion order (the .msg field order)."""


_Dumper.add_representer(OrderedDict, lambda dumper, data: dumper.represent_mapping(
    "tag:yaml.org,2002:map", data.items()))


def _type_label(slot_type) -> str:
    if isinstance(slot_type, idl.BasicType):
        return slot_type.typename
    if isinstance(slot_type, idl.AbstractString):
        return "string"
    if isinstance(slot_type, idl.AbstractWString):
        return "wstring"
    if isinstance(slot_type, idl.NamespacedType):
        return "/".join(slot_type.namespaced_name())
    return "unknown"


def _abbreviate(value, slot_type) -> str:
    element = _type_label(slot_type.value_type)
    if isinstance(slot_type, idl.Array):
        return f"<array type: {element}[{slot_type.size}]>"
    if isinstance(slot_type, idl.BoundedSequence):
        return f"<sequence type: {element}[{slot_type.maximum_size}], length: {len(value)}>"
    return f"<sequence type: {element}, length: {len(value)}>"


def _plain(value, slot_type=None, truncate: int | None = None, no_arr=False, no_str=False):
    """A field value as plain Python data (lists, str, numbers, OrderedDict)."""
    if isinstance(value, bytes):
        cut = truncate is not None and len(value) > truncate
        text = "".join(chr(c) for c in (value[:truncate] if cut else value))
        return text + "..." if cut else text
    if isinstance(value, str):
        if no_str:
            return f"<string length: <{len(value)}>>"
        return value[:truncate] + "..." if truncate is not None and len(value) > truncate else value
    if isinstance(value, (list, tuple, array.array, numpy.ndarray)):
        if no_arr and slot_type is not None:
            return _abbreviate(value, slot_type)
        items = list(value)
        cut = truncate is not None and len(items) > truncate
        items = [_plain(v, None, truncate, no_arr, no_str) for v in (items[:truncate] if cut else items)]
        return items + ["..."] if cut else items
    if isinstance(value, numpy.generic):
        return value.item()
    if isinstance(value, (bool, int, float)):
        return value
    return message_to_ordereddict(value, truncate, no_arr, no_str)


def message_to_ordereddict(msg, truncate: int | None = None, no_arr=False, no_str=False) -> OrderedDict:
    return OrderedDict((name, _plain(getattr(msg, name), slot, truncate, no_arr, no_str))
                       for name, slot in _fields(msg))


def message_to_yaml(msg, truncate: int | None = None, no_arr=False, no_str=False, flow_style=False) -> str:
    """Block-style YAML in field order, as ros2 topic echo prints it (without the '---')."""
    data = message_to_ordereddict(msg, truncate, no_arr, no_str) if hasattr(msg, "SLOT_TYPES") \
        else _plain(msg, None, truncate, no_arr, no_str)
    return yaml.dump(data, Dumper=_Dumper, allow_unicode=True, width=sys.maxsize,
                     default_flow_style=flow_style)


def message_to_csv(msg, truncate: int | None = None, no_arr=False, no_str=False) -> str:
    def text(value, slot_type=None) -> str:
        if isinstance(value, (list, tuple, array.array, numpy.ndarray)):
            if no_arr and slot_type is not None:
                return _abbreviate(value, slot_type)
            out = []
            for i, v in enumerate(value):
                if truncate is not None and i >= truncate:
                    out.append("...")
                    break
                out.append(text(v))
            return ",".join(out)
        if isinstance(value, numpy.generic):
            value = value.item()
        if isinstance(value, (bool, int, float, str, bytes)):
            if no_str and isinstance(value, str):
                return f"<string length: <{len(value)}>>"
            if isinstance(value, (str, bytes)) and truncate is not None and len(value) > truncate:
                value = value[:truncate] + (b"..." if isinstance(value, bytes) else "...")
            return str(value)
        return message_to_csv(value, truncate, no_arr, no_str)

    if not hasattr(msg, "SLOT_TYPES"):
        return text(msg)
    return ",".join(text(getattr(msg, name), slot) for name, slot in _fields(msg))


def get_field(msg, path: str):
    """`--field a.b`: the sub-field of msg."""
    value = msg
    for part in path.split("."):
        if not part:
            continue
        if not hasattr(value, "get_fields_and_field_types") or part not in value.get_fields_and_field_types():
            owner = type_string(value) if hasattr(value, "SLOT_TYPES") else type(value).__name__
            raise CliError(f"Invalid field '{path}': '{owner}' has no field '{part}'")
        value = getattr(value, part)
    return value


def check_field(msg_class, path: str) -> None:
    get_field(msg_class(), path)


# ---------------------------------------------------------------- from YAML
def parse_yaml_values(text: str) -> dict:
    """The VALUES of `ros2 topic pub`: a YAML mapping (empty means all defaults)."""
    try:
        values = yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise CliError(f"Malformed YAML in the passed values{where}: {problem}") from None
    if values is None:
        return {}
    if not isinstance(values, dict):
        raise CliError("The passed value needs to be a dictionary in YAML format")
    return values


_FLOATS = {"float", "double", "long double"}
_INTS = set(idl.INTEGER_TYPES)
_BITS = {"short": 16, "long": 32, "long long": 64}


def _int_range(basic: str) -> tuple[int, int]:
    unsigned = basic.startswith("u")
    bits = _BITS.get(basic.replace("unsigned ", "")) or int(basic.lstrip("uint"))
    return (0, 2**bits - 1) if unsigned else (-2**(bits - 1), 2**(bits - 1) - 1)


def _scalar(value, basic: str, where: str):
    if basic in _FLOATS:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise CliError(f"Failed to populate field '{where}': expected a number, got {value!r}")
        return float(value)
    if basic in _INTS:
        if isinstance(value, bool) or not isinstance(value, int):
            raise CliError(f"Failed to populate field '{where}': expected an integer, got {value!r}")
        low, high = _int_range(basic)
        if not low <= value <= high:  # rclpy checks only with ROS_PYTHON_CHECK_FIELDS=1
            raise CliError(f"Failed to populate field '{where}': {value} is out of range for {basic} [{low}, {high}]")
        return value
    if basic == "boolean":
        if not isinstance(value, bool):
            raise CliError(f"Failed to populate field '{where}': expected true or false, got {value!r}")
        return value
    if basic == "octet":
        if isinstance(value, int) and not isinstance(value, bool):
            return bytes([value])
        return bytes(str(value), "latin-1")[:1]
    if basic in ("char", "wchar"):
        return str(value)[:1] if basic == "wchar" or not isinstance(value, int) else value
    return value


def _convert(value, slot_type, where: str, now: Callable[[], Any]):
    if isinstance(slot_type, idl.NamespacedType):
        cls = _class_of(slot_type)
        full = "/".join(slot_type.namespaced_name())
        if value == "now" and full == "builtin_interfaces/msg/Time":
            return now()
        if value == "auto" and full == "std_msgs/msg/Header":
            return cls(stamp=now())
        if isinstance(value, cls):
            return value
        msg = cls()
        fill_message(msg, value if value is not None else {}, where, now)
        return msg
    if isinstance(slot_type, idl.AbstractNestedType):
        if not isinstance(value, (list, tuple)):
            raise CliError(f"Failed to populate field '{where}': expected a list, got {value!r}")
        if isinstance(slot_type, idl.Array) and len(value) != slot_type.size:
            raise CliError(f"Failed to populate field '{where}': expected {slot_type.size} values, got {len(value)}")
        if isinstance(slot_type, idl.BoundedSequence) and len(value) > slot_type.maximum_size:
            raise CliError(f"Failed to populate field '{where}': at most {slot_type.maximum_size} values, "
                           f"got {len(value)}")
        return [_convert(v, slot_type.value_type, f"{where}[{i}]", now) for i, v in enumerate(value)]
    if isinstance(slot_type, idl.AbstractGenericString):
        return "" if value is None else str(value)
    if isinstance(slot_type, idl.BasicType):
        return _scalar(value, slot_type.typename, where)
    return value


def fill_message(msg, values: dict, where: str = "", now: Callable[[], Any] | None = None) -> None:
    """Set msg's fields from a YAML mapping, recursively, with ros2cli's 'now'/'auto' stamps."""
    if now is None:
        from builtin_interfaces.msg import Time

        def now():
            sec, nanosec = divmod(time.time_ns(), 1_000_000_000)
            return Time(sec=sec, nanosec=nanosec)
    if not isinstance(values, dict):
        raise CliError(f"Failed to populate field '{where or '.'}': expected a mapping, got {values!r}")
    fields = dict(_fields(msg))
    for name, value in values.items():
        path = f"{where}.{name}" if where else str(name)
        if name not in fields:
            raise CliError(f"Failed to populate field: '{type_string(msg)}' has no field '{path}' "
                           f"(fields: {', '.join(fields) or 'none'})")
        try:
            setattr(msg, name, _convert(value, fields[name], path, now))
        except (AssertionError, TypeError, ValueError, OverflowError) as error:
            reason = str(error).splitlines()[0] if str(error) else "value out of range"
            raise CliError(f"Failed to populate field '{path}': {reason}") from None


# --------------------------------------------------------------------------
# QoS
# --------------------------------------------------------------------------
QOS_PROFILES = ["unknown", "system_default", "sensor_data", "services_default", "parameters",
                "parameter_events", "action_status_default", "best_available"]
QOS_HISTORY = ["system_default", "keep_last", "keep_all", "unknown"]
QOS_RELIABILITY = ["system_default", "reliable", "best_effort", "unknown", "best_available"]
QOS_DURABILITY = ["system_default", "transient_local", "volatile", "unknown", "best_available"]


def qos_profile(profile: str | None, depth: int | None, history: str | None,
                reliability: str | None, durability: str | None) -> QoSProfile:
    base = QoSPresetProfiles.get_from_short_key(profile or "system_default")
    qos = QoSProfile(history=base.history, depth=base.depth, reliability=base.reliability,
                     durability=base.durability, lifespan=base.lifespan, deadline=base.deadline,
                     liveliness=base.liveliness,
                     liveliness_lease_duration=base.liveliness_lease_duration)
    if reliability:
        qos.reliability = ReliabilityPolicy.get_from_short_key(reliability)
    if durability:
        qos.durability = DurabilityPolicy.get_from_short_key(durability)
    if history:
        qos.history = HistoryPolicy.get_from_short_key(history)
    if depth is not None:
        qos.depth = depth
    if qos.history == HistoryPolicy.SYSTEM_DEFAULT or (qos.history == HistoryPolicy.KEEP_LAST and qos.depth == 0):
        qos.history, qos.depth = HistoryPolicy.KEEP_LAST, qos.depth or 10
    return qos


def subscription_qos(node: CliNode, topic: str, profile=None, depth=None, history=None,
                     reliability=None, durability=None) -> QoSProfile:
    """ros2cli's choice: what the user asked for, else what all publishers offer.

    RELIABLE only if every publisher is reliable (a reliable reader cannot
    match a best-effort writer), TRANSIENT_LOCAL only if every publisher is.
    """
    qos = qos_profile(profile, depth, history, reliability, durability)
    if profile is not None:
        return qos
    publishers = node.node.get_publishers_info_by_topic(topic)
    if reliability is None:
        qos.reliability = ReliabilityPolicy.RELIABLE
        if publishers and any(p.qos_profile.reliability != ReliabilityPolicy.RELIABLE for p in publishers):
            qos.reliability = ReliabilityPolicy.BEST_EFFORT
    if durability is None:
        qos.durability = DurabilityPolicy.VOLATILE
        if publishers and all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers):
            qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
    return qos


# --------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------
TYPE_LABELS = {
    ParameterType.PARAMETER_BOOL: ("Boolean value is:", "bool_value", "boolean"),
    ParameterType.PARAMETER_INTEGER: ("Integer value is:", "integer_value", "integer"),
    ParameterType.PARAMETER_DOUBLE: ("Double value is:", "double_value", "double"),
    ParameterType.PARAMETER_STRING: ("String value is:", "string_value", "string"),
    ParameterType.PARAMETER_BYTE_ARRAY: ("Byte values are:", "byte_array_value", "byte array"),
    ParameterType.PARAMETER_BOOL_ARRAY: ("Boolean values are:", "bool_array_value", "boolean array"),
    ParameterType.PARAMETER_INTEGER_ARRAY: ("Integer values are:", "integer_array_value", "integer array"),
    ParameterType.PARAMETER_DOUBLE_ARRAY: ("Double values are:", "double_array_value", "double array"),
    ParameterType.PARAMETER_STRING_ARRAY: ("String values are:", "string_array_value", "string array"),
    ParameterType.PARAMETER_NOT_SET: ("Parameter not set.", None, "not set"),
}


def parameter_value(text: str) -> ParameterValue:
    """VALUE of `ros2 param set`, typed as ros2cli does: YAML scalar or list, else string."""
    value = ParameterValue()
    try:
        parsed = yaml.safe_load(text)
    except yaml.YAMLError:
        parsed = text
    if isinstance(parsed, bool):
        value.type, value.bool_value = ParameterType.PARAMETER_BOOL, parsed
    elif isinstance(parsed, int):
        if not -2**63 <= parsed < 2**63:
            raise CliError(f"Integer value out of range: {text}")
        value.type, value.integer_value = ParameterType.PARAMETER_INTEGER, parsed
    elif isinstance(parsed, float):
        value.type, value.double_value = ParameterType.PARAMETER_DOUBLE, parsed
    elif isinstance(parsed, list) and parsed and all(isinstance(v, bool) for v in parsed):
        value.type, value.bool_array_value = ParameterType.PARAMETER_BOOL_ARRAY, parsed
    elif isinstance(parsed, list) and parsed and all(isinstance(v, int) and not isinstance(v, bool) for v in parsed):
        value.type, value.integer_array_value = ParameterType.PARAMETER_INTEGER_ARRAY, parsed
    elif isinstance(parsed, list) and parsed and all(isinstance(v, float) for v in parsed):
        value.type, value.double_array_value = ParameterType.PARAMETER_DOUBLE_ARRAY, parsed
    elif isinstance(parsed, list) and parsed and all(isinstance(v, str) for v in parsed):
        value.type, value.string_array_value = ParameterType.PARAMETER_STRING_ARRAY, parsed
    else:
        value.type, value.string_value = ParameterType.PARAMETER_STRING, text
    return value


def python_value(value: ParameterValue):
    attribute = TYPE_LABELS.get(value.type, (None, None, None))[1]
    if attribute is None:
        return None
    result = getattr(value, attribute)
    return list(result) if isinstance(result, (array.array, numpy.ndarray, list, tuple)) else result


def type_name(parameter_type: int) -> str:
    return TYPE_LABELS.get(parameter_type, (None, None, f"unknown type {parameter_type}"))[2]


class ParameterClient:
    """Calls a remote node's parameter services (rcl_interfaces), with timeouts."""

    SERVICE_WAIT = 5.0

    def __init__(self, cli: CliNode, node_name: str, response_timeout: float | None = None):
        self.cli, self.node_name = cli, node_name
        self.response_timeout = response_timeout

    def _call(self, srv_type, suffix: str, request):
        client = self.cli.node.create_client(srv_type, f"{self.node_name}/{suffix}")
        try:
            if not self.cli.spin_until(client.service_is_ready, self.SERVICE_WAIT):
                raise CliError("Wait for service timed out")
            return self.cli.spin_until_future(client.call_async(request), self.response_timeout)
        finally:
            self.cli.node.destroy_client(client)

    def list(self, prefixes: list[str] | None = None) -> list[str]:
        request = ListParameters.Request(prefixes=list(prefixes or []))
        return sorted(self._call(ListParameters, "list_parameters", request).result.names)

    def get(self, names: list[str]) -> list[ParameterValue]:
        return list(self._call(GetParameters, "get_parameters", GetParameters.Request(names=names)).values)

    def describe(self, names: list[str]):
        return list(self._call(DescribeParameters, "describe_parameters",
                               DescribeParameters.Request(names=names)).descriptors)

    def set(self, pairs: list[tuple[str, ParameterValue]]):
        request = SetParameters.Request(parameters=[Parameter(name=n, value=v) for n, v in pairs])
        return list(self._call(SetParameters, "set_parameters", request).results)


def require_node(cli: CliNode, node_name: str, timeout: float, include_hidden: bool = True) -> str:
    """The node's absolute name once it is discovered, else CliError('Node not found')."""
    name = absolute_name(node_name)
    if not cli.wait_for_node(name, timeout, include_hidden=True):
        raise CliError("Node not found")
    return name

