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


class _Template:
    """One fixed layout of a channel's message records, taken from one message (the first, then odd ones)."""

    def __init__(self, row: bytes, leaves, spans, want):
        self.R = len(row)
        self.R8 = (self.R + 7) & ~7
        padded = np.zeros(self.R8, dtype=np.uint8)
        padded[:self.R] = np.frombuffer(row, dtype=np.uint8)
        mask = np.zeros(self.R8, dtype=bool)
        mask[0:11] = True                        # opcode, record length, channel id
        mask[CDR_HEADER_AT:CDR_BODY_AT] = True   # CDR encapsulation header
        for off, length in spans:
            mask[CDR_BODY_AT + off:CDR_BODY_AT + off + length] = True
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
                if bdt == dt and col + count * size == CDR_BODY_AT + off:
                    self.blocks[-1] = (col, bdt, count + 1, paths + [p])
                    continue
            self.blocks.append((CDR_BODY_AT + off, dt, 1, [p]))

    def match(self, data, offs, ends, out=None):
        """Vectorized: which rows have this layout, and their field columns.

        With *out* (slices of the channel's preallocated columns) the fields
        are copied straight into them, without temporaries.
        """
        n = len(offs)
        rows = np.ndarray((len(data) - self.R8 + 1, self.R8), dtype=np.uint8, buffer=data,
                          strides=(1, 1))
        in_range = offs + self.R <= ends
        m = rows[offs] if in_range.all() else rows[np.where(in_range, offs, 0)]
        diff = (m.view("<u8")[:, self.w0:self.w1] ^ self.E) & self.K
        ok = ~(diff.any(axis=1) if diff.shape[1] > 1 else diff[:, 0] != 0)
        ok &= in_range

        def field(col: int, dt: str, count: int, dst):
            src = m[:, col:col + count * np.dtype(dt).itemsize].view(dt)
            if dst is None:
                return np.ascontiguousarray(src)
            np.copyto(dst, src)
            return dst

        out_blocks = out["__blocks"] if out else [None] * len(self.blocks)
        seg: dict[str, object] = {
            "__log": field(LOG_TIME_AT, "<i8", 1, out["__log"] if out else None)[:, 0],
            "__pub": field(PUBLISH_TIME_AT, "<i8", 1, out["__pub"] if out else None)[:, 0],
        }
        blocks = []
        for (col, dt, count, paths), dst in zip(self.blocks, out_blocks):
            block = field(col, dt, count, dst)
            for j, path in enumerate(paths):
                seg[path] = block[:, j]
            blocks.append((tuple(paths), block))
        seg["__blocks"] = blocks
        for path, value in self.strings.items():
            arr = np.empty(n, dtype=object)
            arr[:] = value
            seg[path] = arr
        seg["__n"] = n
        return ok, seg


def _scatter(seg, part, ok_g, rows, n) -> None:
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


def _concat_blocks(segments) -> dict[str, np.ndarray]:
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


class ChannelDecoder:
    """One channel's decoding state and the columns decoded so far.

    The messages come in batches (:meth:`add_rows`); :meth:`columns` returns the
    documented columns of the channel's type at the end. ``mode`` is 'fast'
    (layout templates, vectorized), 'slow' (message by message) or 'times'
    (log and publish times only: a schema or encoding the walker cannot read).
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
        self.storage = None          # preallocated columns (dict), False = segments
        self.filled = 0
        self.first_strings: dict[str, str] | None = None
        self.segments: list[dict[str, np.ndarray]] = []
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
        n = len(offs)
        if n == 0:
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
        seg = {"__log": np.ascontiguousarray(m[:, LOG_TIME_AT:LOG_TIME_AT + 8]).view("<i8")[:, 0],
               "__pub": np.ascontiguousarray(m[:, PUBLISH_TIME_AT:PUBLISH_TIME_AT + 8]).view("<i8")[:, 0]}
        if not valid.all():
            seg = {k: v[valid] for k, v in seg.items()}
            self.bad_messages += int((~valid).sum())
        seg["__n"] = len(seg["__log"])
        self.segments.append(seg)

    def fast_rows(self, data, offs, ends, capacity: int) -> None:
        """Rows matching a layout template are sliced out; the rest re-decoded.

        A channel keeps up to ``_MAX_TEMPLATES`` layouts, so a channel whose
        first message is atypical (or that alternates between two layouts)
        stays on the vectorized path.
        """
        n = len(offs)
        out = self.storage_slices(n, capacity)
        ok, seg = self.templates[0].match(data, offs, ends, out)
        # The column views into the preallocated storage; any later replacement
        # (NaN promotion, dropped rows, new paths) means "no longer in place".
        views = {k: v for k, v in seg.items() if not k.startswith("__")}
        remaining = np.nonzero(~ok)[0]
        ti = 1
        while len(remaining):
            if ti == len(self.templates):
                if len(self.templates) >= _MAX_TEMPLATES or len(remaining) < max(16, n // 8):
                    break
                r0 = int(remaining[0])
                try:
                    self.add_template(data, int(offs[r0]), int(ends[r0]), first=False)
                except _DECODE_ERRORS:
                    break
            ok_g, part = self.templates[ti].match(data, offs[remaining], ends[remaining])
            ti += 1
            if not ok_g.any():
                continue
            rows = remaining[ok_g]
            _scatter(seg, part, ok_g, rows, n)
            remaining = remaining[~ok_g]
        if len(remaining):
            seg = self.patch_rows(data, offs, ends, seg, remaining)
        if out is not None:
            intact = (set(k for k in seg if not k.startswith("__")) == set(views)
                      and all(seg[k] is views[k] for k in views)
                      and seg["__n"] == n)
            if intact:
                self.filled += n     # the rows are already in place
                return
            self.leave_storage()
        self.segments.append(seg)

    def storage_slices(self, n: int, capacity: int):
        """Slices [filled:filled+n] of the channel's preallocated columns, or None."""
        if self.storage is False:
            return None
        t = self.templates[0]
        if self.storage is None:
            if t.strings or capacity < n:
                self.storage = False
                return None
            self.storage = {
                "__log": np.empty((capacity, 1), np.int64), "__pub": np.empty((capacity, 1), np.int64),
                "__blocks": [np.empty((capacity, count), dt) for _, dt, count, _ in t.blocks]}
            self.filled = 0
        st_ = self.storage
        a, b = self.filled, self.filled + n
        if b > len(st_["__log"]):
            self.leave_storage()
            return None
        return {"__log": st_["__log"][a:b], "__pub": st_["__pub"][a:b],
                "__blocks": [blk[a:b] for blk in st_["__blocks"]]}

    def leave_storage(self) -> None:
        """Switch the channel from preallocated columns to a list of segments."""
        st_ = self.storage
        self.storage = False
        if not st_ or not self.filled:
            return
        self.segments.append(self.storage_segment(st_, self.filled))

    def storage_segment(self, st_, filled: int):
        t = self.templates[0]
        seg = {"__log": st_["__log"][:filled, 0], "__pub": st_["__pub"][:filled, 0],
               "__n": filled, "__blocks": []}
        for (_, _, _, paths), blk in zip(t.blocks, st_["__blocks"]):
            block = blk[:filled]
            for j, path in enumerate(paths):
                seg[path] = block[:, j]
            seg["__blocks"].append((tuple(paths), block))
        return seg

    def patch_rows(self, data, offs, ends, seg, bad_idx):
        """Re-decode template-mismatching rows one by one (correct, slower)."""
        n = seg["__n"]
        keep = np.ones(n, dtype=bool)
        decoded = {}
        for i in bad_idx.tolist():
            off, end = int(offs[i]), int(ends[i])
            try:
                leaves, _, _ = self.decode_one(data, off, end)
            except _DECODE_ERRORS:
                keep[i] = False
                self.bad_messages += 1
                continue
            self.slow_messages += 1
            log, pub = struct.unpack_from("<qq", data, off + LOG_TIME_AT)
            seg["__log"][i] = log
            seg["__pub"][i] = pub
            decoded[i] = {p: v for p, _, dt, v in leaves if self.want(p, dt)}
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

    def slow_rows(self, data, offs, ends) -> None:
        n = len(offs)
        seg = {"__log": np.zeros(n, np.int64), "__pub": np.zeros(n, np.int64), "__n": n}
        self.segments.append(self.patch_rows(data, offs, ends, seg, np.arange(n)))

    @property
    def message_count(self) -> int:
        """Messages decoded so far (skipped ones not counted)."""
        return sum(s["__n"] for s in self.segments) + (self.filled if self.storage else 0)

    def columns(self, warn) -> dict[str, object]:
        """The channel's columns (see :func:`build_columns`), plus ``log_time_ns`` and ``publish_time_ns``."""
        if self.storage:
            self.segments.append(self.storage_segment(self.storage, self.filled))
            self.storage = False
        total = sum(s["__n"] for s in self.segments)
        paths = []
        for s in self.segments:
            for k in s:
                if not k.startswith("__") and k not in paths:
                    paths.append(k)
        leaves = _concat_blocks(self.segments)
        for path in paths:
            if path in leaves:
                continue
            pieces = []
            for s in self.segments:
                v = s.get(path)
                if v is None:
                    v = np.full(s["__n"], np.nan)
                pieces.append(v)
            leaves[path] = pieces[0] if len(pieces) == 1 else np.concatenate(pieces)
        cols: dict[str, object] = {}
        if self.mode != "times":
            try:
                cols = build_columns(self.type_key, leaves, total, self.first_strings or {})
            except (ValueError, TypeError) as exc:
                warn(f"{self.topic}: could not build columns ({exc})")
        for key, name in (("__log", "log_time_ns"), ("__pub", "publish_time_ns")):
            pieces = [s[key] for s in self.segments]
            cols[name] = (np.concatenate(pieces) if pieces
                          else np.empty(0, np.int64)).astype(np.int64, copy=False)
        return cols
