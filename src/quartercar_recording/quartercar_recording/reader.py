"""Fast numpy reader for rosbag2-style MCAP recordings (profile ``ros2``, CDR).

Why it exists: mcap-ros2-support decodes ~70k messages/s in Python, so a 1 h
1 kHz run (~21.6 M messages) would take minutes to analyse.  This reader
decodes millions of messages/s by never touching messages one by one:

1. walk the top-level MCAP records with ``struct`` (a few per chunk);
2. decompress each chunk (zstd/lz4, in a thread pool: the codecs release the
   GIL) and join several chunks into one ~8 MB batch buffer;
3. take the message offsets of every channel from the MessageIndex records
   that follow each chunk (a ``np.frombuffer`` each);
4. per channel, gather the message *records* as rows of a 2-D uint8 array in
   one numpy fancy-indexing call (messages of a channel have a constant size
   here: fixed joint names), check every row's layout-defining bytes
   (record length, channel id, CDR header, sequence counts, string lengths
   and contents) against a template built from the channel's first message,
   and slice the numeric fields out as columns.

Rows that do not match the template (different size, names, counts ...) are
decoded by a per-message CDR walker, so odd messages are slower, never wrong.
Chunks without a usable message index are walked record by record.  Files
without summary/footer (e.g. after SIGKILL) are read up to the last complete
chunk, with ``complete=False`` and a warning.

No rclpy import; numpy at the core.  ``read_recording_slow`` is the reference
implementation on top of ``mcap`` + ``mcap_ros2``.
"""

import mmap
import os
import re
import struct
import zlib
from collections.abc import Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

MAGIC = b"\x89MCAP0\r\n"

OP_HEADER = 0x01
OP_FOOTER = 0x02
OP_SCHEMA = 0x03
OP_CHANNEL = 0x04
OP_MESSAGE = 0x05
OP_CHUNK = 0x06
OP_MESSAGE_INDEX = 0x07
OP_STATISTICS = 0x0B
OP_METADATA = 0x0C
OP_DATA_END = 0x0F

# Message record: opcode(1) length(8) channel(2) sequence(4) log(8) publish(8)
_REC_HDR = 9
_MSG_HDR = 31
_COL_LOG = 15
_COL_PUB = 23
_COL_ENCAP = 31
_COL_BODY = 35
_CDR_LE_HEADERS = (b"\x00\x01",)

# Decompressed bytes per numpy batch: ~2 MB keeps the per-batch temporaries
# in cache (measured fastest between 0.5 and 16 MB).
_BATCH_BYTES = 2 << 20
_MAX_TEMPLATES = 4           # layouts per channel tried on the vectorized path
_MAX_DEPTH = 40

_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_MSGREC = struct.Struct("<HIQQ")


class RecordingError(ValueError):
    """Nothing readable in the file (or it is not an MCAP file)."""


class _Corrupt(Exception):
    """A record or CDR payload is malformed."""


class _Unsupported(Exception):
    """A schema or encoding the CDR walker does not support."""


@dataclass
class Recording:
    """Columns of a recording: ``topics[topic][column] -> np.ndarray``."""
    path: str
    topics: dict[str, dict[str, object]] = field(default_factory=dict)
    types: dict[str, str] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    message_counts: dict[str, int] = field(default_factory=dict)
    complete: bool = False
    warnings: list[str] = field(default_factory=list)
    profile: str = ""
    library: str = ""
    chunks_read: int = 0
    # Per topic: messages decoded by the vectorized path ('fast'), by the
    # per-message walker ('slow') and skipped as malformed ('skipped').
    decode_stats: dict[str, dict[str, int]] = field(default_factory=dict)

    @property
    def total_messages(self) -> int:
        return sum(self.message_counts.values())


# --------------------------------------------------------------------------
# message definitions (ros2msg) -> field lists
# --------------------------------------------------------------------------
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
_FIELD_RE = re.compile(r"^([a-zA-Z0-9_/]+)(<=\d+)?(\[(<=)?(\d*)\])?$")


def _short_name(type_name: str) -> str:
    parts = type_name.split("/")
    return f"{parts[0]}/{parts[-1]}" if len(parts) >= 2 else type_name


def parse_definitions(type_name: str, text: str) -> dict[str, list]:
    """``ros2msg`` text -> ``{'pkg/Type': [(base_type, name, array)]}``.

    ``array`` is None (scalar), -1 (sequence) or N (fixed array).
    """
    registry: dict[str, list] = dict(_BUILTIN_DEFS)
    blocks = re.split(r"^={3,}\s*$", text, flags=re.MULTILINE)
    current = _short_name(type_name)
    for i, block in enumerate(blocks):
        lines = block.splitlines()
        if i > 0:
            # Skip blank lines before the "MSG: name" line.
            while lines and not lines[0].strip():
                lines.pop(0)
            if not lines or not lines[0].startswith("MSG:"):
                raise _Unsupported("schema block without MSG: line")
            current = _short_name(lines[0][4:].strip())
            lines = lines[1:]
        package = current.split("/")[0]
        fields = []
        for raw in lines:
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            tokens = line.split()
            if len(tokens) < 2:
                raise _Unsupported(f"cannot parse definition line {raw!r}")
            if "=" in tokens[1] or (len(tokens) > 2 and tokens[2].startswith("=")):
                continue   # constant
            match = _FIELD_RE.match(tokens[0])
            if not match:
                raise _Unsupported(f"cannot parse field type {tokens[0]!r}")
            base = match.group(1)
            if base == "wstring":
                raise _Unsupported("wstring fields are not supported")
            if base not in _PRIM and base != "string":
                if base == "Header" and "/" not in base:
                    base = "std_msgs/Header"   # ROS 1 habit, still accepted
                base = _short_name(base if "/" in base else f"{package}/{base}")
            if match.group(3) is None:
                array = None
            elif match.group(4) or not match.group(5):
                array = -1
            else:
                array = int(match.group(5))
            fields.append((base, tokens[1], array))
        registry[current] = fields
    return registry


# --------------------------------------------------------------------------
# per-message CDR walker (XCDR1 little endian)
# --------------------------------------------------------------------------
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
                raise _Corrupt("string length beyond end of message")
            length = _U32.unpack_from(data, start + pos)[0]
            if pos + 4 + length > limit:
                raise _Corrupt("string beyond end of message")
            raw = bytes(data[start + pos + 4:start + pos + 4 + length])
            text = raw[:-1].decode("utf-8") if length else ""
            spans.append((pos, 4 + length))
            leaves.append((path, pos, "str", text))
            pos += 4 + length
            return
        code, size = _PRIM[ptype]
        pos += (-pos) & (size - 1)
        if pos + size > limit:
            raise _Corrupt("field beyond end of message")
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
            raise _Unsupported("message definition nests too deep")
        fields = registry.get(key)
        if fields is None:
            raise _Unsupported(f"no definition for {key}")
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
                    raise _Corrupt("sequence length beyond end of message")
                count = _U32.unpack_from(data, start + pos)[0]
                spans.append((pos, 4))
                pos += 4
                if count > limit - pos:   # every element is >= 1 byte
                    raise _Corrupt("sequence longer than the message")
            else:
                count = array
            for i in range(count):
                one(base, f"{path}[{i}]", depth)

    struct_(root, "", 0)
    return leaves, spans, pos


# --------------------------------------------------------------------------
# column builders per message type
# --------------------------------------------------------------------------
def _want_leaf(type_key: str):
    """Which leaves a type's columns need (others are not extracted)."""
    if type_key == "sensor_msgs/JointState":
        return lambda p, dt: dt != "str" and (
            p.startswith("header.stamp.") or p.startswith(("position[", "velocity[", "effort[")))
    if type_key == "sensor_msgs/Imu":
        return lambda p, dt: dt != "str" and (
            p.startswith("header.stamp.") or p.startswith(
                ("orientation.", "angular_velocity.", "linear_acceleration.")))
    if type_key == "std_msgs/String":
        return lambda p, dt: p == "data"
    return lambda p, dt: dt != "str"


def _indexed(leaves: dict[str, np.ndarray], prefix: str, n: int) -> np.ndarray:
    cols = []
    i = 0
    while f"{prefix}[{i}]" in leaves:
        cols.append(leaves[f"{prefix}[{i}]"])
        i += 1
    if not cols:
        return np.empty((n, 0), dtype=np.float64)
    return _stack(cols)


def _stack(cols: list[np.ndarray]) -> np.ndarray:
    """``np.column_stack(cols)`` as float64, free when they are one block already."""
    base = cols[0].base
    n = len(cols[0])
    if (base is not None and base.ndim == 2 and base.shape[1] == len(cols)
            and base.dtype == np.float64 and base.shape[0] >= n
            and all(c.base is base and len(c) == n and c.strides == (base.strides[0],)
                    for c in cols)
            and all(c.__array_interface__["data"][0] - base.__array_interface__["data"][0]
                    == j * base.itemsize for j, c in enumerate(cols))):
        return base[:n]   # the columns already are one (n, k) block: no copy
    return np.column_stack(cols).astype(np.float64, copy=False)


def _stamp(leaves: dict[str, np.ndarray], prefix: str) -> np.ndarray | None:
    sec = leaves.get(prefix + "sec")
    nsec = leaves.get(prefix + "nanosec")
    if sec is None or nsec is None:
        return None
    return sec.astype(np.float64) + nsec.astype(np.float64) * 1e-9


def build_columns(type_key: str, leaves: dict[str, np.ndarray], n: int,
                  first_strings: dict[str, str]) -> dict[str, object]:
    """Leaf arrays (``'position[0]'`` ...) -> the documented columns of a type."""
    cols: dict[str, object] = {}
    if type_key == "sensor_msgs/JointState":
        stamp = _stamp(leaves, "header.stamp.")
        cols["stamp_s"] = stamp if stamp is not None else np.empty(0)
        for name in ("position", "velocity", "effort"):
            cols[name] = _indexed(leaves, name, n)
        names = []
        while f"name[{len(names)}]" in first_strings:
            names.append(first_strings[f"name[{len(names)}]"])
        cols["name"] = names
    elif type_key == "sensor_msgs/Imu":
        stamp = _stamp(leaves, "header.stamp.")
        cols["stamp_s"] = stamp if stamp is not None else np.empty(0)
        for name, axes in (("linear_acceleration", "xyz"), ("angular_velocity", "xyz"),
                           ("orientation", "xyzw")):
            parts = [leaves.get(f"{name}.{a}") for a in axes]
            cols[name] = (_stack(parts) if n and all(p is not None for p in parts)
                          else np.empty((n, len(axes))))
    elif type_key == "std_msgs/Float64":
        cols["data"] = leaves.get("data", np.empty(0)).astype(np.float64, copy=False)
    elif type_key == "rosgraph_msgs/Clock":
        stamp = _stamp(leaves, "clock.")
        cols["clock_s"] = stamp if stamp is not None else np.empty(0)
    elif type_key == "std_msgs/String":
        data = leaves.get("data")
        cols["data"] = [] if data is None else [str(s) for s in data]
    else:
        cols.update(leaves)
        stamp = _stamp(leaves, "header.stamp.")
        if stamp is not None:
            cols["stamp_s"] = stamp
    return cols


# --------------------------------------------------------------------------
# channel state
# --------------------------------------------------------------------------
class _Template:
    """Fixed layout of a channel, from its first message."""

    def __init__(self, row: bytes, leaves, spans, want):
        self.R = len(row)
        self.R8 = (self.R + 7) & ~7
        padded = np.zeros(self.R8, dtype=np.uint8)
        padded[:self.R] = np.frombuffer(row, dtype=np.uint8)
        mask = np.zeros(self.R8, dtype=bool)
        mask[0:11] = True                       # opcode, record length, channel id
        mask[_COL_ENCAP:_COL_BODY] = True       # CDR encapsulation header
        for off, length in spans:
            mask[_COL_BODY + off:_COL_BODY + off + length] = True
        words_mask = np.where(mask, 0xFF, 0).astype(np.uint8).view("<u8")
        words = padded.view("<u8")
        nz = np.nonzero(words_mask)[0]
        self.w0, self.w1 = int(nz[0]), int(nz[-1]) + 1
        self.K = words_mask[self.w0:self.w1].copy()
        self.E = (words[self.w0:self.w1] & self.K).copy()
        self.strings = {p: v for p, _, dt, v in leaves if dt == "str" and want(p, dt)}
        self.blocks = []   # (column, dtype, count, paths)
        numeric = sorted((off, p, dt) for p, off, dt, _ in leaves
                         if dt != "str" and want(p, dt))
        for off, p, dt in numeric:
            size = np.dtype(dt).itemsize
            if self.blocks:
                col, bdt, count, paths = self.blocks[-1]
                if bdt == dt and col + count * size == _COL_BODY + off:
                    self.blocks[-1] = (col, bdt, count + 1, paths + [p])
                    continue
            self.blocks.append((_COL_BODY + off, dt, 1, [p]))


class _Channel:
    def __init__(self, cid: int, topic: str, encoding: str, schema: tuple | None):
        self.id = cid
        self.topic = topic
        self.encoding = encoding
        self.type = schema[0] if schema else ""
        self.type_key = _short_name(self.type) if self.type else ""
        self.registry = None
        self.mode = "times"          # 'fast' | 'slow' | 'times'
        self.reason = ""
        if schema is None:
            self.reason = "no schema"
        elif encoding != "cdr":
            self.reason = f"message encoding {encoding!r} is not cdr"
        elif schema[1] != "ros2msg":
            self.reason = f"schema encoding {schema[1]!r} is not ros2msg"
        else:
            try:
                self.registry = parse_definitions(self.type, schema[2].decode("utf-8"))
                if self.type_key not in self.registry:
                    raise _Unsupported(f"schema text has no definition of {self.type}")
                self.mode = "fast"
            except (_Unsupported, UnicodeDecodeError, ValueError) as exc:
                self.reason = f"schema not understood ({exc})"
        self.want = _want_leaf(self.type_key)
        self.templates: list[_Template] = []
        self.storage = None          # preallocated columns (dict), False = segments
        self.filled = 0
        self.first_strings: dict[str, str] | None = None
        self.segments: list[dict[str, np.ndarray]] = []
        self.bad_messages = 0
        self.slow_messages = 0

    def decode_one(self, buf, off: int, end: int):
        """Slow path: decode the message record at *off* (must end <= *end*)."""
        if off + _MSG_HDR + 4 > end or buf[off] != OP_MESSAGE:
            raise _Corrupt("not a message record")
        length = _U64.unpack_from(buf, off + 1)[0]
        rec_end = off + _REC_HDR + length
        if length < 22 + 4 or rec_end > end:
            raise _Corrupt("message record length out of range")
        if bytes(buf[off + _COL_ENCAP:off + _COL_ENCAP + 2]) not in _CDR_LE_HEADERS:
            raise _Unsupported("CDR encapsulation is not little-endian XCDR1")
        leaves, spans, _ = walk_cdr(self.registry, self.type_key, buf, off + _COL_BODY, rec_end)
        return leaves, spans, rec_end


def _read_str(buf, pos: int, end: int) -> tuple[str, int]:
    if pos + 4 > end:
        raise _Corrupt("string beyond record")
    n = _U32.unpack_from(buf, pos)[0]
    if pos + 4 + n > end:
        raise _Corrupt("string beyond record")
    return bytes(buf[pos + 4:pos + 4 + n]).decode("utf-8", errors="replace"), pos + 4 + n


def _read_map(buf, pos: int, end: int) -> tuple[dict[str, str], int]:
    if pos + 4 > end:
        raise _Corrupt("map beyond record")
    n = _U32.unpack_from(buf, pos)[0]
    stop = pos + 4 + n
    if stop > end:
        raise _Corrupt("map beyond record")
    pos += 4
    out = {}
    while pos < stop:
        k, pos = _read_str(buf, pos, stop)
        v, pos = _read_str(buf, pos, stop)
        out[k] = v
    return out, stop


def _decompress(compression: str, data, size: int) -> bytes:
    if compression == "":
        out = bytes(data)
    elif compression == "zstd":
        import zstandard
        out = zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    elif compression == "lz4":
        import lz4.frame
        out = lz4.frame.decompress(bytes(data))
    else:
        raise _Unsupported(f"unsupported chunk compression {compression!r}")
    if len(out) != size:
        raise _Corrupt(f"chunk decompressed to {len(out)} bytes, expected {size}")
    return out


def _decompress_batch(items) -> tuple[bytes | None, list]:
    """Thread-pool job: decompress chunks; join them into one padded buffer."""
    parts, infos = [], []
    base = 0
    for compression, data, size, crc, indexes, verify in items:
        try:
            raw = _decompress(compression, data, size)
            if verify and crc and zlib.crc32(raw) != crc:
                raise _Corrupt("chunk CRC mismatch")
        except Exception as exc:
            infos.append((None, 0, indexes, f"{type(exc).__name__}: {exc}"))
            continue
        parts.append(raw)
        infos.append((base, len(raw), indexes, ""))
        base += len(raw)
    parts.append(b"\x00" * 16)   # lets 8-byte word views run past the last record
    return b"".join(parts), infos


# --------------------------------------------------------------------------
# the reader
# --------------------------------------------------------------------------
class _Reader:
    def __init__(self, path: str, topics: Iterable[str] | None, verify_crc: bool,
                 threads: int):
        self.path = path
        self.topic_filter = set(topics) if topics is not None else None
        self.verify_crc = verify_crc
        self.threads = max(1, threads)
        self.rec = Recording(path=path)
        self.schemas: dict[int, tuple] = {}
        self.channels: dict[int, _Channel] = {}
        self.stats_counts: dict[int, int] | None = None
        self.expected: dict[int, int] = {}
        self.unknown_channel_messages = 0
        self.corrupt_chunks = 0
        self.anything = False

    def warn(self, text: str) -> None:
        if text not in self.rec.warnings:
            self.rec.warnings.append(text)

    # -- records --------------------------------------------------------
    def handle_schema(self, buf, p: int, end: int) -> None:
        sid = _U16.unpack_from(buf, p)[0]
        name, p = _read_str(buf, p + 2, end)
        encoding, p = _read_str(buf, p, end)
        if p + 4 > end:
            raise _Corrupt("schema data beyond record")
        n = _U32.unpack_from(buf, p)[0]
        if p + 4 + n > end:
            raise _Corrupt("schema data beyond record")
        if sid not in self.schemas:
            self.schemas[sid] = (name, encoding, bytes(buf[p + 4:p + 4 + n]))

    def handle_channel(self, buf, p: int, end: int) -> None:
        cid, sid = struct.unpack_from("<HH", buf, p)
        topic, p = _read_str(buf, p + 4, end)
        encoding, p = _read_str(buf, p, end)
        if cid in self.channels:
            return
        ch = _Channel(cid, topic, encoding, self.schemas.get(sid) if sid else None)
        if ch.mode == "times" and ch.reason:
            self.warn(f"{topic}: {ch.reason}; only log/publish times are read")
        self.channels[cid] = ch

    def handle_metadata(self, buf, p: int, end: int) -> None:
        name, p = _read_str(buf, p, end)
        data, _ = _read_map(buf, p, end)
        self.rec.metadata[name] = data

    def handle_statistics(self, buf, p: int, end: int) -> None:
        # message_count(8) schema(2) channel(4) attach(4) metadata(4) chunk(4) start(8) end(8)
        q = p + 42
        if q + 4 > end:
            raise _Corrupt("statistics record too short")
        n = _U32.unpack_from(buf, q)[0]
        q += 4
        counts = {}
        for i in range(min(n, end - q) // 10):
            cid, count = struct.unpack_from("<HQ", buf, q + 10 * i)
            counts[cid] = count
        self.stats_counts = counts

    def walk_records(self, buf, start: int, end: int, messages: dict | None,
                     toplevel_ok: bool = False) -> int:
        """Walk records in ``buf[start:end]``; collect message offsets per channel.

        Returns the position where walking stopped (``end`` when complete).
        """
        p = start
        while p + _REC_HDR <= end:
            op = buf[p]
            length = _U64.unpack_from(buf, p + 1)[0]
            body = p + _REC_HDR
            if length > end - body:
                return p
            stop = body + length
            try:
                if op == OP_MESSAGE:
                    if messages is not None and length >= 22:
                        cid = _U16.unpack_from(buf, body)[0]
                        messages.setdefault(cid, []).append(p)
                elif op == OP_SCHEMA:
                    self.handle_schema(buf, body, stop)
                elif op == OP_CHANNEL:
                    self.handle_channel(buf, body, stop)
                elif op == OP_METADATA and toplevel_ok:
                    self.handle_metadata(buf, body, stop)
            except (_Corrupt, struct.error) as exc:
                self.warn(f"skipped a malformed record (opcode {op:#x}): {exc}")
            p = stop
        return p

    # -- main scan ------------------------------------------------------
    def read_summary(self, buf, size: int) -> None:
        """Schemas/channels/statistics from the summary section, if any."""
        if size < 8 + 29 + 8 or bytes(buf[size - 8:size]) != MAGIC:
            return
        fp = size - 8 - 29
        if buf[fp] != OP_FOOTER or _U64.unpack_from(buf, fp + 1)[0] != 20:
            return
        summary_start = _U64.unpack_from(buf, fp + 9)[0]
        if not 8 <= summary_start <= fp:
            return
        p = summary_start
        while p + _REC_HDR <= fp:
            op = buf[p]
            length = _U64.unpack_from(buf, p + 1)[0]
            if length > fp - p - _REC_HDR:
                return
            body, stop = p + _REC_HDR, p + _REC_HDR + length
            try:
                if op == OP_SCHEMA:
                    self.handle_schema(buf, body, stop)
                elif op == OP_CHANNEL:
                    self.handle_channel(buf, body, stop)
                elif op == OP_STATISTICS:
                    self.handle_statistics(buf, body, stop)
            except (_Corrupt, struct.error):
                pass
            p = stop

    @staticmethod
    def count_indexed(buf, size: int) -> dict[int, int]:
        """Messages per channel according to the MessageIndex records.

        A quick pass over the top-level records (a few per chunk) so that
        the output columns can be allocated once, at their final size.
        """
        counts: dict[int, int] = {}
        p = 8
        while p + _REC_HDR <= size:
            op = buf[p]
            length = _U64.unpack_from(buf, p + 1)[0]
            if length > size - p - _REC_HDR:
                break
            if op == OP_MESSAGE_INDEX and length >= 6:
                cid = _U16.unpack_from(buf, p + 9)[0]
                counts[cid] = counts.get(cid, 0) + _U32.unpack_from(buf, p + 11)[0] // 16
            elif op in (OP_DATA_END, OP_FOOTER):
                break
            p += _REC_HDR + length
        return counts

    def run(self) -> Recording:
        try:
            size = os.path.getsize(self.path)
        except OSError as exc:
            raise RecordingError(f"{self.path}: cannot open ({exc.strerror or exc})") from None
        if size == 0:
            raise RecordingError(f"{self.path}: empty file, not an MCAP recording")
        try:
            with open(self.path, "rb") as f:
                mm = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        except (OSError, ValueError) as exc:
            raise RecordingError(f"{self.path}: cannot map file ({exc})") from None
        try:
            return self._run(memoryview(mm), size)
        finally:
            try:
                mm.close()
            except BufferError:
                pass   # a numpy view still refers to it; closed when collected

    def _run(self, buf, size: int) -> Recording:
        if size < 8 or bytes(buf[:8]) != MAGIC:
            raise RecordingError(f"{self.path}: not an MCAP file (bad magic bytes)")
        self.read_summary(buf, size)
        self.expected = self.count_indexed(buf, size)
        p = 8
        seen_footer = seen_data_end = False
        pending: list = []
        pending_bytes = 0
        futures = []
        truncated_at = None
        pool = ThreadPoolExecutor(max_workers=self.threads)
        try:
            while p + _REC_HDR <= size:
                op = buf[p]
                length = _U64.unpack_from(buf, p + 1)[0]
                body = p + _REC_HDR
                if length > size - body:
                    truncated_at = p
                    break
                stop = body + length
                try:
                    if op == OP_CHUNK:
                        if length < 40:
                            raise _Corrupt("chunk record too short")
                        usize = _U64.unpack_from(buf, body + 16)[0]
                        crc = _U32.unpack_from(buf, body + 24)[0]
                        compression, q = _read_str(buf, body + 28, stop)
                        if q + 8 > stop:
                            raise _Corrupt("chunk record too short")
                        rlen = _U64.unpack_from(buf, q)[0]
                        if rlen > stop - q - 8 or usize > (1 << 34):
                            raise _Corrupt("chunk records beyond the record")
                        # The MessageIndex records that follow belong to this chunk.
                        indexes: dict | None = None
                        r = stop
                        while r + _REC_HDR <= size and buf[r] == OP_MESSAGE_INDEX:
                            ilen = _U64.unpack_from(buf, r + 1)[0]
                            if ilen > size - r - _REC_HDR or ilen < 6:
                                break
                            if indexes is None:
                                indexes = {}
                            cid = _U16.unpack_from(buf, r + 9)[0]
                            nbytes = _U32.unpack_from(buf, r + 11)[0]
                            nbytes = min(nbytes, ilen - 6) // 16 * 16
                            pairs = np.frombuffer(buf, dtype="<u8", count=nbytes // 8,
                                                  offset=r + 15).reshape(-1, 2)
                            indexes[cid] = pairs[:, 1].astype(np.int64)
                            r += _REC_HDR + ilen
                        stop = r
                        pending.append((compression, buf[q + 8:q + 8 + rlen], usize, crc,
                                        indexes, self.verify_crc))
                        pending_bytes += usize
                        if pending_bytes >= _BATCH_BYTES:
                            futures.append(pool.submit(_decompress_batch, pending))
                            pending, pending_bytes = [], 0
                            while len(futures) > self.threads:
                                self.process_batch(*futures.pop(0).result())
                    elif op == OP_MESSAGE:
                        # Keep file order: finish queued chunks first (unchunked files).
                        if pending:
                            futures.append(pool.submit(_decompress_batch, pending))
                            pending, pending_bytes = [], 0
                        for fut in futures:
                            self.process_batch(*fut.result())
                        futures = []
                        self.toplevel_message(buf, p, stop)
                    elif op == OP_SCHEMA:
                        self.handle_schema(buf, body, stop)
                    elif op == OP_CHANNEL:
                        self.handle_channel(buf, body, stop)
                    elif op == OP_METADATA:
                        self.handle_metadata(buf, body, stop)
                    elif op == OP_STATISTICS:
                        self.handle_statistics(buf, body, stop)
                    elif op == OP_HEADER:
                        self.rec.profile, q = _read_str(buf, body, stop)
                        self.rec.library, _ = _read_str(buf, q, stop)
                    elif op == OP_DATA_END:
                        seen_data_end = True
                    elif op == OP_FOOTER:
                        seen_footer = True
                        p = stop
                        break
                except (_Corrupt, struct.error, ValueError) as exc:
                    self.warn(f"skipped a malformed record (opcode {op:#x}) at byte {p}: {exc}")
                p = stop
            if pending:
                futures.append(pool.submit(_decompress_batch, pending))
            for fut in futures:
                self.process_batch(*fut.result())
        finally:
            pool.shutdown(wait=True)

        self.rec.complete = (seen_footer and seen_data_end and p + 8 == size
                             and bytes(buf[size - 8:size]) == MAGIC)
        if not self.rec.complete:
            where = f"byte {truncated_at}" if truncated_at is not None else f"byte {p}"
            self.warn(f"{self.path}: file is incomplete (no summary/footer; truncated at "
                      f"{where} of {size}), e.g. the recorder was killed; read every "
                      f"complete chunk")
        return self.finish()

    # -- batches --------------------------------------------------------
    def toplevel_message(self, buf, p: int, stop: int) -> None:
        cid = _U16.unpack_from(buf, p + 9)[0]
        ch = self.channels.get(cid)
        if ch is None:
            self.unknown_channel_messages += 1
            return
        if self.topic_filter is not None and ch.topic not in self.topic_filter:
            return
        data = bytes(buf[p:stop]) + b"\x00" * 16
        self.process_channel(ch, data, np.array([0], dtype=np.int64),
                             np.array([stop - p], dtype=np.int64))

    def process_batch(self, data: bytes | None, infos: list) -> None:
        per_channel: dict[int, list[np.ndarray]] = {}
        per_channel_end: dict[int, list[np.ndarray]] = {}
        for base, clen, indexes, error in infos:
            if base is None:
                self.corrupt_chunks += 1
                self.warn(f"skipped an unreadable chunk ({error})")
                continue
            self.anything = True
            self.rec.chunks_read += 1
            end = base + clen
            offsets = self.chunk_offsets(data, base, end, indexes)
            for cid, offs in offsets.items():
                per_channel.setdefault(cid, []).append(offs)
                per_channel_end.setdefault(cid, []).append(np.full(len(offs), end, np.int64))
        jobs = []
        for cid, parts in per_channel.items():
            ch = self.channels.get(cid)
            n = sum(len(x) for x in parts)
            if ch is None:
                self.unknown_channel_messages += n
                continue
            if self.topic_filter is not None and ch.topic not in self.topic_filter:
                continue
            offs = parts[0] if len(parts) == 1 else np.concatenate(parts)
            ends = (per_channel_end[cid][0] if len(parts) == 1
                    else np.concatenate(per_channel_end[cid]))
            jobs.append((ch, data, offs, ends))
        # (Processing channels in parallel threads was measured: no gain, the
        # GIL-holding parts dominate once decompression runs in the pool.)
        for job in jobs:
            self.process_channel(*job)

    def chunk_offsets(self, data, base: int, end: int, indexes: dict | None):
        """Absolute message offsets per channel for one chunk of *data*."""
        clen = end - base
        if indexes:
            good = {}
            ok = True
            for cid, rel in indexes.items():
                if len(rel) and (rel.min() < 0 or rel.max() + _MSG_HDR > clen):
                    ok = False
                    break
                if len(rel):
                    good[cid] = np.sort(rel) + base
            if ok and good:
                first = min(int(v[0]) for v in good.values())
                # Schema/Channel records written into the chunk precede its messages.
                stop = self.walk_records(data, base, first, None)
                known = all(cid in self.channels for cid in good)
                # Like mcap's indexed reader we trust a well-formed index; the cheap
                # check is that the last indexed record ends exactly at the chunk end.
                last = max(int(v[-1]) for v in good.values())
                tail = _U64.unpack_from(data, last + 1)[0] + _REC_HDR + last
                if stop == first and known and tail == end:
                    return good
            self.warn("a chunk had an inconsistent message index; walked it record by record")
        elif indexes is None:
            self.warn("a chunk had no message index (file cut after it?); walked it record "
                      "by record")
        found: dict[int, list] = {}
        stop = self.walk_records(data, base, end, found)
        if stop != end:
            self.warn("a chunk ended in the middle of a record; read the records before it")
        return {cid: np.asarray(v, dtype=np.int64) for cid, v in found.items()}

    def process_channel(self, ch: _Channel, data, offs: np.ndarray, ends: np.ndarray) -> None:
        n = len(offs)
        if n == 0:
            return
        if ch.mode == "fast" and not ch.templates:
            self.make_template(ch, data, int(offs[0]), int(ends[0]), first=True)
        if ch.mode == "fast":
            self.fast_rows(ch, data, offs, ends)
        elif ch.mode == "slow":
            self.slow_rows(ch, data, offs, ends)
        else:
            self.time_rows(ch, data, offs, ends)

    def make_template(self, ch: _Channel, data, off: int, end: int, first: bool) -> bool:
        try:
            leaves, spans, rec_end = ch.decode_one(data, off, end)
        except (_Corrupt, _Unsupported, struct.error, UnicodeDecodeError) as exc:
            if first:
                # The first message is odd: decode this channel message by message.
                ch.mode = "slow" if isinstance(exc, _Corrupt) else "times"
                if ch.mode == "times":
                    self.warn(f"{ch.topic}: cannot decode ({exc}); only log/publish times "
                              f"are read")
            return False
        if first:
            ch.first_strings = {p: v for p, _, dt, v in leaves if dt == "str"}
        ch.templates.append(_Template(bytes(data[off:rec_end]), leaves, spans, ch.want))
        return True

    def time_rows(self, ch: _Channel, data, offs, ends) -> None:
        rows = np.ndarray((len(data) - _MSG_HDR + 1, _MSG_HDR), dtype=np.uint8, buffer=data,
                          strides=(1, 1))
        valid = offs + _MSG_HDR <= ends
        m = rows[np.where(valid, offs, 0)]
        seg = {"__log": np.ascontiguousarray(m[:, _COL_LOG:_COL_LOG + 8]).view("<i8")[:, 0],
               "__pub": np.ascontiguousarray(m[:, _COL_PUB:_COL_PUB + 8]).view("<i8")[:, 0]}
        if not valid.all():
            seg = {k: v[valid] for k, v in seg.items()}
            ch.bad_messages += int((~valid).sum())
        seg["__n"] = len(seg["__log"])
        ch.segments.append(seg)

    @staticmethod
    def match_template(t: _Template, data, offs, ends, out=None):
        """Vectorized: which rows have *t*'s layout, and their field columns.

        With *out* (slices of the channel's preallocated columns) the fields
        are copied straight into them, without temporaries.
        """
        n = len(offs)
        rows = np.ndarray((len(data) - t.R8 + 1, t.R8), dtype=np.uint8, buffer=data,
                          strides=(1, 1))
        in_range = offs + t.R <= ends
        m = rows[offs] if in_range.all() else rows[np.where(in_range, offs, 0)]
        diff = (m.view("<u8")[:, t.w0:t.w1] ^ t.E) & t.K
        ok = ~(diff.any(axis=1) if diff.shape[1] > 1 else diff[:, 0] != 0)
        ok &= in_range

        def field(col: int, dt: str, count: int, dst):
            src = m[:, col:col + count * np.dtype(dt).itemsize].view(dt)
            if dst is None:
                return np.ascontiguousarray(src)
            np.copyto(dst, src)
            return dst

        out_blocks = out["__blocks"] if out else [None] * len(t.blocks)
        seg: dict[str, object] = {
            "__log": field(_COL_LOG, "<i8", 1, out["__log"] if out else None)[:, 0],
            "__pub": field(_COL_PUB, "<i8", 1, out["__pub"] if out else None)[:, 0],
        }
        blocks = []
        for (col, dt, count, paths), dst in zip(t.blocks, out_blocks):
            block = field(col, dt, count, dst)
            for j, path in enumerate(paths):
                seg[path] = block[:, j]
            blocks.append((tuple(paths), block))
        seg["__blocks"] = blocks
        for path, value in t.strings.items():
            arr = np.empty(n, dtype=object)
            arr[:] = value
            seg[path] = arr
        seg["__n"] = n
        return ok, seg

    def fast_rows(self, ch: _Channel, data, offs, ends) -> None:
        """Rows matching a layout template are sliced out; the rest re-decoded.

        A channel keeps up to ``_MAX_TEMPLATES`` layouts, so a channel whose
        first message is atypical (or that alternates between two layouts)
        stays on the vectorized path.
        """
        n = len(offs)
        out = self.storage_slices(ch, n)
        ok, seg = self.match_template(ch.templates[0], data, offs, ends, out)
        # The column views into the preallocated storage; any later replacement
        # (NaN promotion, dropped rows, new paths) means "no longer in place".
        views = {k: v for k, v in seg.items() if not k.startswith("__")}
        remaining = np.nonzero(~ok)[0]
        ti = 1
        while len(remaining):
            if ti == len(ch.templates):
                if len(ch.templates) >= _MAX_TEMPLATES or len(remaining) < max(16, n // 8):
                    break
                r0 = int(remaining[0])
                if not self.make_template(ch, data, int(offs[r0]), int(ends[r0]), first=False):
                    break
            ok_g, part = self.match_template(ch.templates[ti], data, offs[remaining],
                                             ends[remaining])
            ti += 1
            if not ok_g.any():
                continue
            rows = remaining[ok_g]
            self.scatter(seg, part, ok_g, rows, n)
            remaining = remaining[~ok_g]
        if len(remaining):
            seg = self.patch_rows(ch, data, offs, ends, seg, remaining)
        if out is not None:
            intact = (set(k for k in seg if not k.startswith("__")) == set(views)
                      and all(seg[k] is views[k] for k in views)
                      and seg["__n"] == n)
            if intact:
                ch.filled += n     # the rows are already in place
                return
            self.leave_storage(ch)
        ch.segments.append(seg)

    def storage_slices(self, ch: _Channel, n: int):
        """Slices [filled:filled+n] of the channel's preallocated columns, or None."""
        if ch.storage is False:
            return None
        t = ch.templates[0]
        if ch.storage is None:
            cap = self.expected.get(ch.id, 0)
            if t.strings or cap < n:
                ch.storage = False
                return None
            ch.storage = {
                "__log": np.empty((cap, 1), np.int64), "__pub": np.empty((cap, 1), np.int64),
                "__blocks": [np.empty((cap, count), dt) for _, dt, count, _ in t.blocks]}
            ch.filled = 0
        st_ = ch.storage
        a, b = ch.filled, ch.filled + n
        if b > len(st_["__log"]):
            self.leave_storage(ch)
            return None
        out = {"__log": st_["__log"][a:b], "__pub": st_["__pub"][a:b],
               "__blocks": [blk[a:b] for blk in st_["__blocks"]]}
        return out

    def leave_storage(self, ch: _Channel) -> None:
        """Switch a channel from preallocated columns to a list of segments."""
        st_ = ch.storage
        ch.storage = False
        if not st_ or not ch.filled:
            return
        ch.segments.append(self.storage_segment(ch, st_, ch.filled))

    @staticmethod
    def storage_segment(ch: _Channel, st_, filled: int):
        t = ch.templates[0]
        seg = {"__log": st_["__log"][:filled, 0], "__pub": st_["__pub"][:filled, 0],
               "__n": filled, "__blocks": []}
        for (_, _, _, paths), blk in zip(t.blocks, st_["__blocks"]):
            block = blk[:filled]
            for j, path in enumerate(paths):
                seg[path] = block[:, j]
            seg["__blocks"].append((tuple(paths), block))
        return seg

    @staticmethod
    def scatter(seg, part, ok_g, rows, n) -> None:
        """Write the matched rows of another template's columns into *seg*."""
        seg["__blocks"] = []
        seg["__log"][rows] = part["__log"][ok_g]
        seg["__pub"][rows] = part["__pub"][ok_g]
        paths = {k for k in seg if not k.startswith("__")} | {
            k for k in part if not k.startswith("__")}
        for path in paths:
            arr = seg.get(path)
            src = part.get(path)
            if arr is None:
                arr = (np.empty(n, dtype=object) if src.dtype == object
                       else np.full(n, np.nan))
            elif src is None or (src.dtype != arr.dtype and arr.dtype != object):
                arr = arr.astype(np.float64)
            if src is None:
                if arr.dtype != object:
                    arr[rows] = np.nan
            else:
                arr[rows] = src[ok_g]
            seg[path] = arr

    def patch_rows(self, ch, data, offs, ends, seg, bad_idx):
        """Re-decode template-mismatching rows one by one (correct, slower)."""
        n = seg["__n"]
        keep = np.ones(n, dtype=bool)
        decoded = {}
        for i in bad_idx.tolist():
            off, end = int(offs[i]), int(ends[i])
            try:
                leaves, _, _ = ch.decode_one(data, off, end)
            except (_Corrupt, _Unsupported, struct.error, UnicodeDecodeError):
                keep[i] = False
                ch.bad_messages += 1
                continue
            ch.slow_messages += 1
            log, pub = struct.unpack_from("<qq", data, off + _COL_LOG)
            seg["__log"][i] = log
            seg["__pub"][i] = pub
            decoded[i] = {p: v for p, _, dt, v in leaves if ch.want(p, dt)}
        paths = set(k for k in seg if not k.startswith("__"))
        for values in decoded.values():
            paths.update(values)
        for path in paths:
            arr = seg.get(path)
            complete = arr is not None and all(path in v for v in decoded.values())
            if not complete:
                if arr is None:
                    if any(isinstance(v.get(path), str) for v in decoded.values()):
                        arr = np.empty(n, dtype=object)
                    else:
                        arr = np.full(n, np.nan)
                elif arr.dtype != object:
                    arr = arr.astype(np.float64)
                seg[path] = arr
            for i, values in decoded.items():
                value = values.get(path)
                if value is None:
                    if arr.dtype != object:
                        arr[i] = np.nan
                else:
                    arr[i] = value
        seg["__blocks"] = []   # leaves may have been replaced: rebuild from leaves
        if not keep.all():
            seg = {k: (v[keep] if not k.startswith("__") else v) for k, v in seg.items()}
            seg["__n"] = int(keep.sum())
        return seg

    def slow_rows(self, ch: _Channel, data, offs, ends) -> None:
        n = len(offs)
        seg = {"__log": np.zeros(n, np.int64), "__pub": np.zeros(n, np.int64), "__n": n}
        self_patch = self.patch_rows(ch, data, offs, ends, seg, np.arange(n))
        ch.segments.append(self_patch)

    # -- result ---------------------------------------------------------
    @staticmethod
    def concat_blocks(segments) -> dict[str, np.ndarray]:
        """Concatenate (n, k) field blocks shared by every segment.

        The leaves become column views of one 2-D array, so building e.g.
        ``position`` (n, k) needs no second copy (see :func:`_indexed`).
        """
        if not segments:
            return {}
        common = None
        for s in segments:
            keys = {paths for paths, _ in s.get("__blocks", [])}
            common = keys if common is None else common & keys
        leaves = {}
        for paths in sorted(common or ()):
            pieces = [next(b for p, b in s["__blocks"] if p == paths) for s in segments]
            big = pieces[0] if len(pieces) == 1 else np.concatenate(pieces)
            for j, path in enumerate(paths):
                leaves[path] = big[:, j]
        return leaves

    def finish(self) -> Recording:
        rec = self.rec
        for ch in self.channels.values():
            if self.topic_filter is not None and ch.topic not in self.topic_filter:
                continue
            if ch.storage:
                ch.segments.append(self.storage_segment(ch, ch.storage, ch.filled))
                ch.storage = False
            total = sum(s["__n"] for s in ch.segments)
            paths = []
            for s in ch.segments:
                for k in s:
                    if not k.startswith("__") and k not in paths:
                        paths.append(k)
            leaves = self.concat_blocks(ch.segments)
            for path in paths:
                if path in leaves:
                    continue
                pieces = []
                for s in ch.segments:
                    v = s.get(path)
                    if v is None:
                        v = np.full(s["__n"], np.nan)
                    pieces.append(v)
                leaves[path] = pieces[0] if len(pieces) == 1 else np.concatenate(pieces)
            cols: dict[str, object] = {}
            if ch.mode != "times":
                try:
                    cols = build_columns(ch.type_key, leaves, total, ch.first_strings or {})
                except (ValueError, TypeError) as exc:
                    self.warn(f"{ch.topic}: could not build columns ({exc})")
            for key, name in (("__log", "log_time_ns"), ("__pub", "publish_time_ns")):
                pieces = [s[key] for s in ch.segments]
                cols[name] = (np.concatenate(pieces) if pieces
                              else np.empty(0, np.int64)).astype(np.int64, copy=False)
            topic = ch.topic if ch.topic not in rec.topics else f"{ch.topic}#{ch.id}"
            rec.topics[topic] = cols
            rec.types[topic] = ch.type
            rec.message_counts[topic] = total
            rec.decode_stats[topic] = {"fast": total - ch.slow_messages if ch.mode == "fast" else 0,
                                       "slow": ch.slow_messages, "skipped": ch.bad_messages}
            if ch.bad_messages:
                self.warn(f"{ch.topic}: skipped {ch.bad_messages} malformed messages")
            if (rec.complete and self.stats_counts is not None
                    and self.stats_counts.get(ch.id, total) != total and not ch.bad_messages):
                self.warn(f"{ch.topic}: statistics say {self.stats_counts[ch.id]} messages, "
                          f"read {total}")
        if self.unknown_channel_messages:
            self.warn(f"skipped {self.unknown_channel_messages} messages of undeclared channels")
        if not self.anything and not rec.topics and not rec.metadata:
            raise RecordingError(
                f"{self.path}: no readable data (MCAP header present but no complete chunk, "
                f"channel or metadata record)")
        return rec


def read_recording(path: str, topics: Iterable[str] | None = None, *,
                   verify_crc: bool = False, threads: int = 2) -> Recording:
    """Read a recording into numpy columns (see module doc).

    Raises :class:`RecordingError` only when nothing is readable; otherwise
    problems are reported in ``Recording.warnings``.
    """
    path = os.fspath(path)
    try:
        return _Reader(path, topics, verify_crc, threads).run()
    except RecordingError:
        raise
    except (MemoryError, KeyboardInterrupt):
        raise
    except Exception as exc:
        raise RecordingError(f"{path}: unreadable recording ({type(exc).__name__}: {exc})") \
            from None


# --------------------------------------------------------------------------
# reference implementation (mcap + mcap_ros2), slow
# --------------------------------------------------------------------------
def _flatten(msg, prefix: str, out: dict) -> None:
    for name in msg.__slots__:
        value = getattr(msg, name)
        path = prefix + name
        if hasattr(value, "__slots__"):
            _flatten(value, path + ".", out)
        elif isinstance(value, (list, tuple)):
            for i, item in enumerate(value):
                if hasattr(item, "__slots__"):
                    _flatten(item, f"{path}[{i}].", out)
                else:
                    out[f"{path}[{i}]"] = item
        else:
            out[path] = value


def read_recording_slow(path: str, topics: Iterable[str] | None = None) -> Recording:
    """Reference reader: ``mcap.reader`` + ``mcap_ros2`` decoding, message by message.

    Complete files only (the mcap reader raises on files without summary).
    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    path = os.fspath(path)
    wanted = set(topics) if topics is not None else None
    rec = Recording(path=path, complete=True)
    per_topic: dict[str, list] = {}
    try:
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            header = reader.get_header()
            rec.profile, rec.library = header.profile, header.library
            for m in reader.iter_metadata():
                rec.metadata[m.name] = dict(m.metadata)
            for schema, channel, message, decoded in reader.iter_decoded_messages(
                    log_time_order=False):
                if wanted is not None and channel.topic not in wanted:
                    continue
                leaves: dict = {}
                _flatten(decoded, "", leaves)
                rec.types[channel.topic] = schema.name if schema else ""
                per_topic.setdefault(channel.topic, []).append(
                    (message.log_time, message.publish_time, leaves))
    except Exception as exc:
        raise RecordingError(f"{path}: unreadable by the reference reader "
                             f"({type(exc).__name__}: {exc})") from None
    for topic, rows in per_topic.items():
        type_key = _short_name(rec.types[topic])
        want = _want_leaf(type_key)
        n = len(rows)
        paths: list = []
        for _, _, leaves in rows:
            for k in leaves:
                if k not in paths:
                    paths.append(k)
        leaf_arrays = {}
        first_strings = {k: v for k, v in rows[0][2].items() if isinstance(v, str)}
        for p in paths:
            values = [leaves.get(p) for _, _, leaves in rows]
            is_str = any(isinstance(v, str) for v in values)
            if not want(p, "str" if is_str else "num"):
                continue
            if is_str:
                leaf_arrays[p] = np.array(values, dtype=object)
            elif any(v is None for v in values):
                leaf_arrays[p] = np.array([np.nan if v is None else v for v in values],
                                          dtype=np.float64)
            else:
                leaf_arrays[p] = np.array(values)
        cols = build_columns(type_key, leaf_arrays, n, first_strings)
        cols["log_time_ns"] = np.array([r[0] for r in rows], dtype=np.int64)
        cols["publish_time_ns"] = np.array([r[1] for r in rows], dtype=np.int64)
        rec.topics[topic] = cols
        rec.message_counts[topic] = n
    return rec
