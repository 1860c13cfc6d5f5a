"""Message types and values: classes from type names, messages to YAML/CSV, YAML values into messages.

Output follows `ros2 topic echo` (rosidl_runtime_py's layout); input follows `ros2 topic pub`.
"""
from __future__ import annotations

import array
import importlib
import sys
import time
from collections import OrderedDict
from collections.abc import Callable, Iterable
from typing import Any

import numpy
import rosidl_parser.definition as idl
import yaml

from quartercar_ros2cli.api import CliError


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


def message_filter(expression: str) -> Callable[[object], bool]:
    """`--filter EXPR` of echo and hz: a predicate of the message `m` from a Python expression (with Python's
    builtins, as ros2topic's); CliError if it does not compile or, on a message, fails."""
    try:
        compiled = compile(expression, "<filter>", "eval")
    except SyntaxError as error:
        raise CliError(f"Invalid --filter expression: {error.msg}") from None

    def accept(m) -> bool:
        try:
            return bool(eval(compiled, {}, {"m": m}))
        except Exception as error:
            raise CliError(f"--filter expression failed: {error}") from None
    return accept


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


def has_auto_stamps(values) -> bool:
    """Whether the YAML values ask for 'now' or 'auto' stamps (to be refreshed at each publication)."""
    if isinstance(values, dict):
        return any(has_auto_stamps(v) for v in values.values())
    if isinstance(values, list):
        return any(has_auto_stamps(v) for v in values)
    return values in ("now", "auto")
