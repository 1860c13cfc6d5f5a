"""Message columns: a channel's CDR messages decoded into numpy arrays, mostly without touching them one by one.

Messages of a channel have a constant size here (fixed joint names), so the records of a batch are gathered as
rows of a 2-D uint8 array in one fancy-indexing call. Every row's layout-defining bytes (record length, channel
id, CDR header, sequence counts, string lengths and contents) are checked against a template built from one
message by :func:`.cdr_walker.walk_cdr`, and the numeric fields are sliced out as columns, straight into
preallocated arrays when the channel's message count is known. Rows that match no template are decoded by the
walker, so odd messages are slower, never wrong. :func:`build_columns` turns the leaves into the documented
columns of each type.
"""

import struct
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .cdr_walker import parse_definitions, short_name, walk_cdr
from .mcap_file import (
    CDR_BODY_AT,
    CDR_HEADER_AT,
    LOG_TIME_AT,
    MESSAGE_HEADER,
    OP_MESSAGE,
    PUBLISH_TIME_AT,
    RECORD_HEADER,
    U64,
    MalformedData,
    SchemaRecord,
    UnsupportedFormat,
)

_CDR_LE_HEADERS = (b"\x00\x01",)
_MAX_TEMPLATES = 4           # layouts per channel tried on the vectorized path
_DECODE_ERRORS = (MalformedData, UnsupportedFormat, struct.error, UnicodeDecodeError)


def want_leaf(type_key: str):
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


@dataclass
class Segment:
    """Decoded messages of one batch, or the filled rows of a channel's preallocated columns."""
    log_time_ns: np.ndarray                   # (n,) int64
    publish_time_ns: np.ndarray               # (n,) int64
    leaves: dict[str, np.ndarray] = field(default_factory=dict)   # leaf path -> (n,) column
    # (paths, (n, k) block) of which those leaves are the columns: no copy to build e.g. ``position``. Emptied
    # once a leaf may have been replaced.
    blocks: list[tuple[tuple[str, ...], np.ndarray]] = field(default_factory=list)

    @property
    def count(self) -> int:
        return len(self.log_time_ns)

    def rows(self, keep: np.ndarray) -> "Segment":
        """The segment's rows where *keep* is true."""
        return Segment(self.log_time_ns[keep], self.publish_time_ns[keep],
                       {path: column[keep] for path, column in self.leaves.items()})

    def add_block(self, paths: tuple[str, ...], block: np.ndarray) -> None:
        for j, path in enumerate(paths):
            self.leaves[path] = block[:, j]
        self.blocks.append((paths, block))


@dataclass
class RawColumns:
    """Where a template's fields go: the times as (n, 1) int64 and one (n, k) array per block of the template."""
    log_time_ns: np.ndarray
    publish_time_ns: np.ndarray
    blocks: list[np.ndarray]

    @classmethod
    def allocate(cls, rows: int, template: "_Template") -> "RawColumns":
        return cls(np.empty((rows, 1), np.int64), np.empty((rows, 1), np.int64),
                   [np.empty((rows, block.count), block.dtype) for block in template.blocks])

    def __len__(self) -> int:
        return len(self.log_time_ns)

    def rows(self, start: int, stop: int) -> "RawColumns":
        return RawColumns(self.log_time_ns[start:stop], self.publish_time_ns[start:stop],
                          [block[start:stop] for block in self.blocks])

    def segment(self, rows: int, template: "_Template") -> Segment:
        """The first *rows* as a segment, the leaves being column views of the blocks."""
        segment = Segment(self.log_time_ns[:rows, 0], self.publish_time_ns[:rows, 0])
        for spec, block in zip(template.blocks, self.blocks):
            segment.add_block(spec.paths, block[:rows])
        return segment


class FieldBlock(NamedTuple):
    """Numeric fields next to each other in a message, of one dtype: copied out as one (n, count) block."""
    at: int                  # byte position in the record
    dtype: str
    count: int
    paths: tuple[str, ...]


class _Template:
    """One fixed layout of a channel's message records, taken from one message (the first, then odd ones)."""

    def __init__(self, row: bytes, leaves, spans, want):
        self.size = len(row)
        self.padded_size = (self.size + 7) & ~7
        padded = np.zeros(self.padded_size, dtype=np.uint8)
        padded[:self.size] = np.frombuffer(row, dtype=np.uint8)
        mask = np.zeros(self.padded_size, dtype=bool)
        mask[0:11] = True                        # opcode, record length, channel id
        mask[CDR_HEADER_AT:CDR_BODY_AT] = True   # CDR encapsulation header
        for off, length in spans:
            mask[CDR_BODY_AT + off:CDR_BODY_AT + off + length] = True
        mask_words = np.where(mask, 0xFF, 0).astype(np.uint8).view("<u8")
        words = padded.view("<u8")
        checked = np.nonzero(mask_words)[0]
        # The 8-byte words [first_word, end_word) hold every checked byte: (word & mask) must equal expected.
        self.first_word, self.end_word = int(checked[0]), int(checked[-1]) + 1
        self.mask_words = mask_words[self.first_word:self.end_word].copy()
        self.expected_words = (words[self.first_word:self.end_word] & self.mask_words).copy()
        self.strings = {p: v for p, _, dt, v in leaves if dt == "str" and want(p, dt)}
        self.blocks: list[FieldBlock] = []
        numeric = sorted((off, p, dt) for p, off, dt, _ in leaves if dt != "str" and want(p, dt))
        for off, p, dt in numeric:
            size = np.dtype(dt).itemsize
            last = self.blocks[-1] if self.blocks else None
            if last and last.dtype == dt and last.at + last.count * size == CDR_BODY_AT + off:
                self.blocks[-1] = last._replace(count=last.count + 1, paths=(*last.paths, p))
            else:
                self.blocks.append(FieldBlock(CDR_BODY_AT + off, dt, 1, (p,)))

    def match(self, data, offs, ends, out: RawColumns | None = None) -> tuple[np.ndarray, Segment]:
        """Vectorized: which rows have this layout, and their field columns.

        With *out* (rows of the channel's preallocated columns) the fields are copied straight into them,
        without temporaries.
        """
        n = len(offs)
        rows = np.ndarray((len(data) - self.padded_size + 1, self.padded_size), dtype=np.uint8, buffer=data,
                          strides=(1, 1))
        in_range = offs + self.size <= ends
        m = rows[offs] if in_range.all() else rows[np.where(in_range, offs, 0)]
        diff = (m.view("<u8")[:, self.first_word:self.end_word] ^ self.expected_words) & self.mask_words
        ok = ~(diff.any(axis=1) if diff.shape[1] > 1 else diff[:, 0] != 0)
        ok &= in_range

        def copied(at: int, dt: str, count: int, dst):
            src = m[:, at:at + count * np.dtype(dt).itemsize].view(dt)
            if dst is None:
                return np.ascontiguousarray(src)
            np.copyto(dst, src)
            return dst

        segment = Segment(copied(LOG_TIME_AT, "<i8", 1, out.log_time_ns if out else None)[:, 0],
                          copied(PUBLISH_TIME_AT, "<i8", 1, out.publish_time_ns if out else None)[:, 0])
        for block, dst in zip(self.blocks, out.blocks if out else [None] * len(self.blocks)):
            segment.add_block(block.paths, copied(block.at, block.dtype, block.count, dst))
        for path, value in self.strings.items():
            column = np.empty(n, dtype=object)
            column[:] = value
            segment.leaves[path] = column
        return ok, segment


def _scatter(segment: Segment, part: Segment, matched: np.ndarray, rows: np.ndarray) -> None:
    """Write the *matched* rows of another template's columns (*part*) into *segment*'s *rows*."""
    n = segment.count
    segment.blocks = []
    segment.log_time_ns[rows] = part.log_time_ns[matched]
    segment.publish_time_ns[rows] = part.publish_time_ns[matched]
    for path in set(segment.leaves) | set(part.leaves):
        column = segment.leaves.get(path)
        src = part.leaves.get(path)
        if column is None:
            column = np.empty(n, dtype=object) if src.dtype == object else np.full(n, np.nan)
        elif src is None or (src.dtype != column.dtype and column.dtype != object):
            column = column.astype(np.float64)
        if src is None:
            if column.dtype != object:
                column[rows] = np.nan
        else:
            column[rows] = src[matched]
        segment.leaves[path] = column


def _concat_blocks(segments: list[Segment]) -> dict[str, np.ndarray]:
    """Concatenate (n, k) field blocks shared by every segment.

    The leaves become column views of one 2-D array, so building e.g.
    ``position`` (n, k) needs no second copy (see :func:`_indexed`).
    """
    if not segments:
        return {}
    common = None
    for s in segments:
        keys = {paths for paths, _ in s.blocks}
        common = keys if common is None else common & keys
    leaves = {}
    for paths in sorted(common or ()):
        pieces = [next(b for p, b in s.blocks if p == paths) for s in segments]
        big = pieces[0] if len(pieces) == 1 else np.concatenate(pieces)
        for j, path in enumerate(paths):
            leaves[path] = big[:, j]
    return leaves


class ChannelDecoder:
    """One channel's decoding state and the columns decoded so far.

    The messages come in batches (:meth:`add_rows`); :meth:`columns` returns the documented columns of the
    channel's type at the end. ``mode`` is 'fast' (layout templates, vectorized), 'slow' (message by message)
    or 'times' (log and publish times only: a schema or encoding the walker cannot read).

    The decoded rows are kept in ``segments``, and, while every batch matches the first template and the
    channel's message count is known, in ``preallocated`` instead: columns allocated once at their final size,
    of which the first ``filled`` rows are decoded.
    """

    def __init__(self, cid: int, topic: str, encoding: str, schema: SchemaRecord | None):
        self.id = cid
        self.topic = topic
        self.type = schema.name if schema else ""
        self.type_key = short_name(self.type) if self.type else ""
        self.registry = None
        self.mode = "times"
        self.reason = ""
        if schema is None:
            self.reason = "no schema"
        elif encoding != "cdr":
            self.reason = f"message encoding {encoding!r} is not cdr"
        elif schema.encoding != "ros2msg":
            self.reason = f"schema encoding {schema.encoding!r} is not ros2msg"
        else:
            try:
                self.registry = parse_definitions(self.type, schema.data.decode("utf-8"))
                if self.type_key not in self.registry:
                    raise UnsupportedFormat(f"schema text has no definition of {self.type}")
                self.mode = "fast"
            except (UnsupportedFormat, UnicodeDecodeError, ValueError) as exc:
                self.reason = f"schema not understood ({exc})"
        self.want = want_leaf(self.type_key)
        self.templates: list[_Template] = []
        self.preallocated: RawColumns | None = None
        self.may_preallocate = True      # until the first fast batch decides, or a batch does not fit
        self.filled = 0
        self.first_strings: dict[str, str] | None = None
        self.segments: list[Segment] = []
        self.bad_messages = 0
        self.slow_messages = 0

    def decode_one(self, buf, off: int, end: int):
        """Slow path: decode the message record at *off* (must end <= *end*)."""
        if off + MESSAGE_HEADER + 4 > end or buf[off] != OP_MESSAGE:
            raise MalformedData("not a message record")
        length = U64.unpack_from(buf, off + 1)[0]
        rec_end = off + RECORD_HEADER + length
        if length < 22 + 4 or rec_end > end:
            raise MalformedData("message record length out of range")
        if bytes(buf[off + CDR_HEADER_AT:off + CDR_HEADER_AT + 2]) not in _CDR_LE_HEADERS:
            raise UnsupportedFormat("CDR encapsulation is not little-endian XCDR1")
        leaves, spans, _ = walk_cdr(self.registry, self.type_key, buf, off + CDR_BODY_AT, rec_end)
        return leaves, spans, rec_end

    def add_rows(self, data, offs: np.ndarray, ends: np.ndarray, capacity: int, warn) -> None:
        """Decode the message records at *offs* in *data* (each must end by *ends*).

        *data* has 16 bytes of padding after its last record. *capacity* is the
        channel's expected total of messages (for preallocated columns, 0 if
        unknown); *warn* takes a warning text.
        """
        if len(offs) == 0:
            return
        if self.mode == "fast" and not self.templates:
            try:
                self.add_template(data, int(offs[0]), int(ends[0]), first=True)
            except _DECODE_ERRORS as exc:
                # The first message is odd: decode this channel message by message.
                self.mode = "slow" if isinstance(exc, MalformedData) else "times"
                if self.mode == "times":
                    warn(f"{self.topic}: cannot decode ({exc}); only log/publish times are read")
        if self.mode == "fast":
            self.fast_rows(data, offs, ends, capacity)
        elif self.mode == "slow":
            self.slow_rows(data, offs, ends)
        else:
            self.time_rows(data, offs, ends)

    def add_template(self, data, off: int, end: int, first: bool) -> None:
        """Add the layout of the message at *off* (raises if it does not decode)."""
        leaves, spans, rec_end = self.decode_one(data, off, end)
        if first:
            self.first_strings = {p: v for p, _, dt, v in leaves if dt == "str"}
        self.templates.append(_Template(bytes(data[off:rec_end]), leaves, spans, self.want))

    def time_rows(self, data, offs, ends) -> None:
        rows = np.ndarray((len(data) - MESSAGE_HEADER + 1, MESSAGE_HEADER), dtype=np.uint8,
                          buffer=data, strides=(1, 1))
        valid = offs + MESSAGE_HEADER <= ends
        m = rows[np.where(valid, offs, 0)]
        segment = Segment(np.ascontiguousarray(m[:, LOG_TIME_AT:LOG_TIME_AT + 8]).view("<i8")[:, 0],
                          np.ascontiguousarray(m[:, PUBLISH_TIME_AT:PUBLISH_TIME_AT + 8]).view("<i8")[:, 0])
        if not valid.all():
            segment = segment.rows(valid)
            self.bad_messages += int((~valid).sum())
        self.segments.append(segment)

    def fast_rows(self, data, offs, ends, capacity: int) -> None:
        """Rows matching a layout template are sliced out; the rest re-decoded.

        A channel keeps up to ``_MAX_TEMPLATES`` layouts, so a channel whose
        first message is atypical (or that alternates between two layouts)
        stays on the vectorized path.
        """
        n = len(offs)
        out = self.preallocated_rows(n, capacity)
        ok, segment = self.templates[0].match(data, offs, ends, out)
        # The column views into the preallocated columns; any later replacement
        # (NaN promotion, dropped rows, new paths) means "no longer in place".
        views = dict(segment.leaves)
        remaining = np.nonzero(~ok)[0]
        template_index = 1
        while len(remaining):
            if template_index == len(self.templates):
                if len(self.templates) >= _MAX_TEMPLATES or len(remaining) < max(16, n // 8):
                    break
                first = int(remaining[0])
                try:
                    self.add_template(data, int(offs[first]), int(ends[first]), first=False)
                except _DECODE_ERRORS:
                    break
            matched, part = self.templates[template_index].match(data, offs[remaining], ends[remaining])
            template_index += 1
            if not matched.any():
                continue
            _scatter(segment, part, matched, remaining[matched])
            remaining = remaining[~matched]
        if len(remaining):
            segment = self.patch_rows(data, offs, ends, segment, remaining)
        if out is not None:
            if (segment.leaves.keys() == views.keys() and all(segment.leaves[k] is views[k] for k in views)
                    and segment.count == n):
                self.filled += n     # the rows are already in place
                return
            self.leave_preallocated()
        self.segments.append(segment)

    def preallocated_rows(self, n: int, capacity: int) -> RawColumns | None:
        """Rows [filled:filled+n] of the channel's preallocated columns, or None (then decoded into a segment)."""
        if not self.may_preallocate:
            return None
        template = self.templates[0]
        if self.preallocated is None:
            if template.strings or capacity < n:
                self.may_preallocate = False
                return None
            self.preallocated = RawColumns.allocate(capacity, template)
            self.filled = 0
        if self.filled + n > len(self.preallocated):
            self.leave_preallocated()
            return None
        return self.preallocated.rows(self.filled, self.filled + n)

    def leave_preallocated(self) -> None:
        """Go on in segments: the preallocated columns' filled rows become the last segment."""
        self.may_preallocate = False
        if self.preallocated is not None and self.filled:
            self.segments.append(self.preallocated.segment(self.filled, self.templates[0]))
        self.preallocated = None
        self.filled = 0

    def patch_rows(self, data, offs, ends, segment: Segment, bad_rows: np.ndarray) -> Segment:
        """Re-decode template-mismatching rows one by one (correct, slower); rows that do not decode are
        dropped."""
        n = segment.count
        keep = np.ones(n, dtype=bool)
        decoded = {}
        for i in bad_rows.tolist():
            off, end = int(offs[i]), int(ends[i])
            try:
                leaves, _, _ = self.decode_one(data, off, end)
            except _DECODE_ERRORS:
                keep[i] = False
                self.bad_messages += 1
                continue
            self.slow_messages += 1
            segment.log_time_ns[i], segment.publish_time_ns[i] = struct.unpack_from("<qq", data, off + LOG_TIME_AT)
            decoded[i] = {p: v for p, _, dt, v in leaves if self.want(p, dt)}
        paths = set(segment.leaves)
        for values in decoded.values():
            paths.update(values)
        for path in paths:
            _patch_column(segment, path, decoded, n)
        segment.blocks = []   # leaves may have been replaced: rebuild from leaves
        return segment if keep.all() else segment.rows(keep)

    def slow_rows(self, data, offs, ends) -> None:
        n = len(offs)
        segment = Segment(np.zeros(n, np.int64), np.zeros(n, np.int64))
        self.segments.append(self.patch_rows(data, offs, ends, segment, np.arange(n)))

    @property
    def message_count(self) -> int:
        """Messages decoded so far (skipped ones not counted)."""
        return sum(s.count for s in self.segments) + self.filled

    def columns(self, warn) -> dict[str, object]:
        """The channel's columns (see :func:`build_columns`), plus ``log_time_ns`` and ``publish_time_ns``."""
        if self.preallocated is not None:
            self.segments.append(self.preallocated.segment(self.filled, self.templates[0]))
            self.preallocated = None
            self.filled = 0
        total = sum(s.count for s in self.segments)
        paths = list(dict.fromkeys(path for s in self.segments for path in s.leaves))
        leaves = _concat_blocks(self.segments)
        for path in paths:
            if path in leaves:
                continue
            pieces = [s.leaves.get(path) if path in s.leaves else np.full(s.count, np.nan) for s in self.segments]
            leaves[path] = pieces[0] if len(pieces) == 1 else np.concatenate(pieces)
        cols: dict[str, object] = {}
        if self.mode != "times":
            try:
                cols = build_columns(self.type_key, leaves, total, self.first_strings or {})
            except (ValueError, TypeError) as exc:
                warn(f"{self.topic}: could not build columns ({exc})")
        for name in ("log_time_ns", "publish_time_ns"):
            pieces = [getattr(s, name) for s in self.segments]
            cols[name] = (np.concatenate(pieces) if pieces
                          else np.empty(0, np.int64)).astype(np.int64, copy=False)
        return cols


def _patch_column(segment: Segment, path: str, decoded: dict[int, dict], n: int) -> None:
    """Write the re-decoded rows' values of one leaf into *segment* (NaN where a row has none), promoting the
    column to float64 (or creating it) when it cannot hold them."""
    column = segment.leaves.get(path)
    complete = column is not None and all(path in v for v in decoded.values())
    if not complete:
        if column is None:
            if any(isinstance(v.get(path), str) for v in decoded.values()):
                column = np.empty(n, dtype=object)
            else:
                column = np.full(n, np.nan)
        elif column.dtype != object:
            column = column.astype(np.float64)
        segment.leaves[path] = column
    for i, values in decoded.items():
        value = values.get(path)
        if value is None:
            if column.dtype != object:
                column[i] = np.nan
        else:
            column[i] = value
