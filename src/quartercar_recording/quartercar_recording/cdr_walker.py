"""ROS 2 message definitions (``ros2msg`` schema text) and a per-message CDR walker (XCDR1, little endian).

The walker is the reader's exact path: it decodes one message into its leaves and records the bytes that
define the message's layout, from which :mod:`.cdr_columns` builds the template for the vectorized path, and
it decodes the messages that match no template.
"""

import re
import struct

from .mcap_file import U32, MalformedData, UnsupportedFormat

_PRIM = {
    "bool": ("u1", 1), "byte": ("u1", 1), "char": ("u1", 1), "uint8": ("u1", 1),
    "int8": ("i1", 1), "int16": ("<i2", 2), "uint16": ("<u2", 2), "int32": ("<i4", 4),
    "uint32": ("<u4", 4), "int64": ("<i8", 8), "uint64": ("<u8", 8),
    "float32": ("<f4", 4), "float64": ("<f8", 8),
}
_STRUCT_CODES = {"u1": "B", "i1": "b", "<i2": "h", "<u2": "H", "<i4": "i", "<u4": "I",
                 "<i8": "q", "<u8": "Q", "<f4": "f", "<f8": "d"}
_PRIM_STRUCT = {code: struct.Struct("<" + _STRUCT_CODES[code]) for code in _STRUCT_CODES}
_BUILTIN_DEFS = {
    "builtin_interfaces/Time": [("int32", "sec", None), ("uint32", "nanosec", None)],
    "builtin_interfaces/Duration": [("int32", "sec", None), ("uint32", "nanosec", None)],
}
_MAX_DEPTH = 40   # nesting of message definitions
_FIELD_RE = re.compile(r"^([a-zA-Z0-9_/]+)(<=\d+)?(\[(<=)?(\d*)\])?$")


def short_name(type_name: str) -> str:
    """``pkg/msg/Type`` -> ``pkg/Type``, the key of a type in the definitions registry."""
    parts = type_name.split("/")
    return f"{parts[0]}/{parts[-1]}" if len(parts) >= 2 else type_name


def parse_definitions(type_name: str, text: str) -> dict[str, list]:
    """``ros2msg`` text -> ``{'pkg/Type': [(base_type, name, array)]}``.

    ``array`` is None (scalar), -1 (sequence) or N (fixed array).
    """
    registry: dict[str, list] = dict(_BUILTIN_DEFS)
    blocks = re.split(r"^={3,}\s*$", text, flags=re.MULTILINE)
    current = short_name(type_name)
    for i, block in enumerate(blocks):
        lines = block.splitlines()
        if i > 0:
            # Skip blank lines before the "MSG: name" line.
            while lines and not lines[0].strip():
                lines.pop(0)
            if not lines or not lines[0].startswith("MSG:"):
                raise UnsupportedFormat("schema block without MSG: line")
            current = short_name(lines[0][4:].strip())
            lines = lines[1:]
        package = current.split("/")[0]
        fields = []
        for raw in lines:
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            tokens = line.split()
            if len(tokens) < 2:
                raise UnsupportedFormat(f"cannot parse definition line {raw!r}")
            if "=" in tokens[1] or (len(tokens) > 2 and tokens[2].startswith("=")):
                continue   # constant
            match = _FIELD_RE.match(tokens[0])
            if not match:
                raise UnsupportedFormat(f"cannot parse field type {tokens[0]!r}")
            base = match.group(1)
            if base == "wstring":
                raise UnsupportedFormat("wstring fields are not supported")
            if base not in _PRIM and base != "string":
                if base == "Header" and "/" not in base:
                    base = "std_msgs/Header"   # ROS 1 habit, still accepted
                base = short_name(base if "/" in base else f"{package}/{base}")
            if match.group(3) is None:
                array = None
            elif match.group(4) or not match.group(5):
                array = -1
            else:
                array = int(match.group(5))
            fields.append((base, tokens[1], array))
        registry[current] = fields
    return registry


def walk_cdr(registry: dict[str, list], root: str, data, start: int, end: int):
    """Decode one CDR body ``data[start:end]`` (after the 4-byte header).

    Returns ``(leaves, spans, size)``: ``leaves`` = list of
    ``(path, offset, dtype, value)`` (dtype 'str' for strings), ``spans`` =
    layout-defining ``(offset, length)`` byte ranges (sequence counts, string
    lengths + contents), offsets relative to *start*.
    """
    leaves = []
    spans = []
    limit = end - start
    pos = 0

    def prim(ptype: str, path: str) -> None:
        nonlocal pos
        if ptype == "string":
            pos += (-pos) & 3
            if pos + 4 > limit:
                raise MalformedData("string length beyond end of message")
            length = U32.unpack_from(data, start + pos)[0]
            if pos + 4 + length > limit:
                raise MalformedData("string beyond end of message")
            raw = bytes(data[start + pos + 4:start + pos + 4 + length])
            text = raw[:-1].decode("utf-8") if length else ""
            spans.append((pos, 4 + length))
            leaves.append((path, pos, "str", text))
            pos += 4 + length
            return
        code, size = _PRIM[ptype]
        pos += (-pos) & (size - 1)
        if pos + size > limit:
            raise MalformedData("field beyond end of message")
        leaves.append((path, pos, code, _PRIM_STRUCT[code].unpack_from(data, start + pos)[0]))
        pos += size

    def one(base: str, path: str, depth: int) -> None:
        if base in _PRIM or base == "string":
            prim(base, path)
        else:
            struct_(base, path + ".", depth + 1)

    def struct_(key: str, prefix: str, depth: int) -> None:
        nonlocal pos
        if depth > _MAX_DEPTH:
            raise UnsupportedFormat("message definition nests too deep")
        fields = registry.get(key)
        if fields is None:
            raise UnsupportedFormat(f"no definition for {key}")
        if not fields:
            prim("uint8", prefix + "structure_needs_at_least_one_member")
            return
        for base, name, array in fields:
            path = prefix + name
            if array is None:
                one(base, path, depth)
                continue
            if array < 0:
                pos += (-pos) & 3
                if pos + 4 > limit:
                    raise MalformedData("sequence length beyond end of message")
                count = U32.unpack_from(data, start + pos)[0]
                spans.append((pos, 4))
                pos += 4
                if count > limit - pos:   # every element is >= 1 byte
                    raise MalformedData("sequence longer than the message")
            else:
                count = array
            for i in range(count):
                one(base, f"{path}[{i}]", depth)

    struct_(root, "", 0)
    return leaves, spans, pos
