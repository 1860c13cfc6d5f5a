"""Build rosbag2-style ``ros2msg`` schema text ("complete message definitions").

The text is what rosbag2's MCAP storage plugin stores in a Schema record
(rosbag2_storage_mcap ``MessageDefinitionCache::get_full_text``):

* the top-level ``.msg`` file verbatim (comments included), then
* for every nested non-primitive type, recursively and each only once, in
  sorted order of the names as they are *written in the referencing file*:
  a newline, a line of 80 ``=``, a line ``MSG: <name>`` and that type's
  ``.msg`` text.

rosbag2 spells the ``MSG:`` name exactly as the field references it (for
``std_msgs/Header header`` that is ``MSG: std_msgs/Header``); the MCAP ros2
profile readers (mcap_ros2, Foxglove) accept both that and ``pkg/msg/Type``.
We reproduce rosbag2 byte for byte so that files are indistinguishable.

No rclpy import here: the module is used by offline tools too.
"""

import json
import os
import re
import sys

try:  # the authoritative source of share directories in a sourced ROS workspace
    from ament_index_python.packages import get_package_share_directory
except ImportError:  # pragma: no cover - a venv without ROS: the share directories under its prefix only
    get_package_share_directory = None

SEPARATOR = "=" * 80

PRIMITIVE_TYPES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16",
    "uint16", "int32", "uint32", "int64", "uint64", "string", "wstring",
})

# Same pattern rosbag2 uses to find field types in a .msg text (comment lines
# start with '#', which is not in the character class, so they never match).
_FIELD_TYPE_RE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_TYPE_NAME_RE = re.compile(
    r"^([a-zA-Z][a-zA-Z0-9_]*)/(?:(msg|srv)/)?([a-zA-Z][a-zA-Z0-9_]*)$")

# Guard against pathological recursive definitions (rosbag2 uses 50 too).
_MAX_DEPTH = 50


class SchemaError(ValueError):
    """A message definition could not be found or understood."""


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """``'sensor_msgs/msg/Imu'`` or ``'sensor_msgs/Imu'`` -> ``('sensor_msgs', 'msg', 'Imu')``."""
    match = _TYPE_NAME_RE.match(type_name or "")
    if not match:
        raise SchemaError(
            f"message type name {type_name!r} is not of the form 'pkg/msg/Type'")
    return match.group(1), match.group(2) or "msg", match.group(3)


def normalize_type_name(type_name: str) -> str:
    """Canonical ``pkg/msg/Type`` spelling of a type name."""
    pkg, ns, name = split_type_name(type_name)
    return f"{pkg}/{ns}/{name}"


def _share_directories(package: str) -> list[str]:
    """Candidate share directories of *package*, ament index first."""
    candidates = []
    if get_package_share_directory is not None:
        try:
            candidates.append(get_package_share_directory(package))
        except Exception:   # PackageNotFoundError, or no ament index at all
            pass
    # Fallback: a venv that has the message packages installed under its prefix.
    for prefix in (sys.prefix, sys.base_prefix):
        candidates.append(os.path.join(prefix, "share", package))
    return candidates


def find_definition_file(type_name: str) -> str:
    """Path of the ``.msg`` file of *type_name*; raises :class:`SchemaError`."""
    pkg, ns, name = split_type_name(type_name)
    tried = []
    for share in _share_directories(pkg):
        path = os.path.join(share, ns, name + ".msg")
        tried.append(path)
        if os.path.isfile(path):
            return path
    raise SchemaError(f'no .msg definition for {type_name} (looked in {", ".join(tried)})')


def read_definition(type_name: str) -> str:
    """The verbatim ``.msg`` text of one type."""
    with open(find_definition_file(type_name), encoding="utf-8") as f:
        return f.read()


def dependencies(msg_text: str, package: str) -> list[str]:
    """Non-primitive field types referenced by *msg_text*, sorted, as written.

    A type without a package (``Foo``) belongs to *package* (``package/Foo``).
    """
    deps: set[str] = set()
    for match in _FIELD_TYPE_RE.finditer(msg_text):
        field_type = match.group(1)
        if field_type in PRIMITIVE_TYPES:
            continue
        deps.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return sorted(deps)


def message_definition(type_name: str, _cache: dict[str, str] | None = None) -> str:
    """Complete ``ros2msg`` definition of *type_name*, as rosbag2 writes it."""
    cache: dict[str, str] = {} if _cache is None else _cache
    seen: set[str] = set()

    def text_of(name: str) -> str:
        if name not in cache:
            cache[name] = read_definition(name)
        return cache[name]

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise SchemaError(f"recursion too deep resolving the definition of {type_name}")
        text = text_of(name)
        package = split_type_name(name)[0]
        for dep in dependencies(text, package):
            if dep in seen:
                continue
            seen.add(dep)
            text += "\n" + SEPARATOR + "\n" + "MSG: " + dep + "\n" + append(dep, depth - 1)
        return text

    return append(type_name, _MAX_DEPTH)


def split_definition(full_text: str) -> dict[str, str]:
    """Inverse of :func:`message_definition`: ``{name as written: msg text}``.

    The first (top-level) block is returned under the key ``''``.
    """
    blocks: dict[str, str] = {}
    parts = re.split(r"^={3,}$\n?", full_text, flags=re.MULTILINE)
    for i, part in enumerate(parts):
        if i == 0:
            blocks[""] = part
            continue
        match = re.match(r"MSG:\s+(\S+)\n?", part)
        if match:
            blocks[match.group(1)] = part[match.end():]
        else:
            blocks[f"?{i}"] = part
    return blocks


def type_hash(type_name: str) -> str:
    """RIHS01 type-description hash of *type_name* ('' when unknown).

    Jazzy installs ``<share>/<pkg>/msg/<Type>.json`` with the hashes; rosbag2
    stores the hash as channel metadata ``topic_type_hash``.
    """
    try:
        path = find_definition_file(type_name)[:-len(".msg")] + ".json"
        with open(path, encoding="utf-8") as f:
            doc = json.load(f)
        wanted = normalize_type_name(type_name)
        for entry in doc.get("type_hashes", []):
            if entry.get("type_name") == wanted:
                return str(entry.get("hash_string", ""))
    except (OSError, ValueError, SchemaError, AttributeError):
        pass
    return ""
