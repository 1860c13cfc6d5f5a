"""The package's one MCAP reader: records, the summary, chunks, and the recovery of cut or damaged files.

Both readers of the package read files through :class:`McapFile`: the columnar reader (:mod:`.reader`) and the
player (:mod:`.player`). It walks records and parses them with ``struct`` (why not mcap's own reader: the package
README, "One MCAP reader"), uses the summary and the message indexes, decompresses chunks, and bounds every size a
file declares: :func:`walk` never goes past the buffer it is given (the file, a record, a chunk),
:func:`chunk_fields` refuses a chunk whose records run past it or that declares more than
:data:`MAX_CHUNK_BYTES`, and :func:`decompress` never produces more than a chunk declares. A file without a
usable summary is read by :meth:`McapFile.scan`, which recovers every record up to the first that is cut short;
its warnings (:class:`Warnings`) are the only texts either reader gives about a damaged file. The message layout
constants are here too, for :mod:`.cdr_columns`. No rclpy and no mcap import here.
"""
from __future__ import annotations

import mmap
import os
import struct
import zlib
from collections import namedtuple
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import lz4.frame
import numpy as np
import zstandard

MAGIC = b"\x89MCAP0\r\n"

OP_HEADER = 0x01
OP_FOOTER = 0x02
OP_SCHEMA = 0x03
OP_CHANNEL = 0x04
OP_MESSAGE = 0x05
OP_CHUNK = 0x06
OP_MESSAGE_INDEX = 0x07
OP_CHUNK_INDEX = 0x08
OP_STATISTICS = 0x0B
OP_METADATA = 0x0C
OP_METADATA_INDEX = 0x0D
OP_DATA_END = 0x0F

RECORD_HEADER = 9   # every record: opcode(1) length(8)
# A chunk declaring more is refused before any allocation: it bounds a reader's memory (a few chunks are in
# memory at once) on a hostile file. Writers' chunks are far smaller (ours 512 KiB, rosbag2's and mcap's ~1 MiB).
MAX_CHUNK_BYTES = 64 << 20
# Message record: opcode(1) length(8) channel(2) sequence(4) log time(8) publish time(8), then the data,
# which for CDR starts with the 4-byte encapsulation header. Byte positions from the record's start:
MESSAGE_HEADER = 31
LOG_TIME_AT = 15
PUBLISH_TIME_AT = 23
CDR_HEADER_AT = 31
CDR_BODY_AT = 35

# Decompressed bytes per numpy batch: about 2 MB keeps the per-batch temporaries in cache.
BATCH_BYTES = 2 << 20

U16 = struct.Struct("<H")
U32 = struct.Struct("<I")
U64 = struct.Struct("<Q")
_MESSAGE_FIELDS = struct.Struct("<HIQQ")   # channel, sequence, log time, publish time
_FOOTER_LENGTH = 20   # summary start(8) summary offset start(8) summary CRC(4)


class MalformedData(Exception):
    """A record or CDR payload is malformed."""


class UnsupportedFormat(Exception):
    """A compression, schema or encoding the reader does not support."""


# What reading a damaged record or chunk can raise.
READ_ERRORS = (MalformedData, UnsupportedFormat, struct.error, IndexError, ValueError)


class RecordingError(ValueError):
    """Nothing readable in the file (or it is not an MCAP file)."""


# ---------------------------------------------------------------------------
# records
# ---------------------------------------------------------------------------
# The records as read: the fields a reader of this package uses (times in ns, ids int, metadata dict[str, str]).
SchemaRecord = namedtuple("SchemaRecord", "id name encoding data")   # data: bytes, the schema text
ChannelRecord = namedtuple("ChannelRecord", "id schema_id topic message_encoding metadata")
HeaderRecord = namedtuple("HeaderRecord", "profile library")
MetadataRecord = namedtuple("MetadataRecord", "name data")
StatisticsRecord = namedtuple("StatisticsRecord",
                              "message_count message_start_time message_end_time channel_message_counts")
ChunkIndexRecord = namedtuple("ChunkIndexRecord", "message_start_time message_end_time chunk_start_offset")
MetadataIndexRecord = namedtuple("MetadataIndexRecord", "offset name")


@dataclass(frozen=True)
class ChunkRecord:
    """A chunk record, its fields checked (:func:`chunk_fields`): ``records`` is its (compressed) slice of the
    file, ``indexes`` maps a channel id to the message offsets in the decompressed chunk (the MessageIndex records
    that follow it; None when none follows)."""
    offset: int          # of the record's opcode byte in the file
    start_ns: int
    end_ns: int
    compression: str
    records: memoryview
    uncompressed_size: int
    crc: int
    indexes: dict[int, np.ndarray] | None


class MessageRecord:
    """A message record at ``buf[offset:stop]`` (its data is ``buf[offset + MESSAGE_HEADER:stop]``)."""
    __slots__ = ("offset", "stop", "channel_id", "sequence", "log_time", "publish_time")

    def __init__(self, buf, offset: int, stop: int):
        if stop - offset - RECORD_HEADER < _MESSAGE_FIELDS.size:
            raise MalformedData("message record too short")
        self.offset, self.stop = offset, stop
        self.channel_id, self.sequence, self.log_time, self.publish_time = _MESSAGE_FIELDS.unpack_from(
            buf, offset + RECORD_HEADER)


def walk(buf, start: int, end: int):
    """``(opcode, body, stop)`` of each record in ``buf[start:end]``, in order, where the record is
    ``buf[body - RECORD_HEADER:stop]``. Stops before the first record that runs past *end* (a caller
    compares the last *stop* with *end* to tell a complete walk from a cut one)."""
    p = start
    while p + RECORD_HEADER <= end:
        length = U64.unpack_from(buf, p + 1)[0]
        if length > end - p - RECORD_HEADER:
            return
        yield buf[p], p + RECORD_HEADER, p + RECORD_HEADER + length
        p += RECORD_HEADER + length


def read_string(buf, pos: int, end: int) -> tuple[str, int]:
    """The MCAP string (uint32 length, UTF-8 bytes) at *pos*, and the position after it."""
    if pos + 4 > end:
        raise MalformedData("string beyond record")
    n = U32.unpack_from(buf, pos)[0]
    if pos + 4 + n > end:
        raise MalformedData("string beyond record")
    return bytes(buf[pos + 4:pos + 4 + n]).decode("utf-8", errors="replace"), pos + 4 + n


def read_string_map(buf, pos: int, end: int) -> tuple[dict[str, str], int]:
    """The MCAP ``map<string, string>`` (uint32 byte length, key/value strings) at *pos*, and the position after it."""
    if pos + 4 > end:
        raise MalformedData("map beyond record")
    n = U32.unpack_from(buf, pos)[0]
    stop = pos + 4 + n
    if stop > end:
        raise MalformedData("map beyond record")
    pos += 4
    out = {}
    while pos < stop:
        k, pos = read_string(buf, pos, stop)
        v, pos = read_string(buf, pos, stop)
        out[k] = v
    return out, stop


# The parsers below take the record body ``buf[body:end]`` (after opcode and length).
def parse_header(buf, body: int, end: int) -> HeaderRecord:
    profile, q = read_string(buf, body, end)
    library, _ = read_string(buf, q, end)
    return HeaderRecord(profile, library)


def parse_schema(buf, body: int, end: int) -> SchemaRecord:
    sid = U16.unpack_from(buf, body)[0]
    name, p = read_string(buf, body + 2, end)
    encoding, p = read_string(buf, p, end)
    if p + 4 > end:
        raise MalformedData("schema data beyond record")
    n = U32.unpack_from(buf, p)[0]
    if p + 4 + n > end:
        raise MalformedData("schema data beyond record")
    return SchemaRecord(sid, name, encoding, bytes(buf[p + 4:p + 4 + n]))


def parse_channel(buf, body: int, end: int) -> ChannelRecord:
    """A channel whose metadata map is damaged keeps its topic, with no metadata."""
    cid, sid = struct.unpack_from("<HH", buf, body)
    topic, p = read_string(buf, body + 4, end)
    encoding, p = read_string(buf, p, end)
    try:
        metadata, _ = read_string_map(buf, p, end)
    except MalformedData:
        metadata = {}
    return ChannelRecord(cid, sid, topic, encoding, metadata)


def parse_metadata(buf, body: int, end: int) -> MetadataRecord:
    name, p = read_string(buf, body, end)
    data, _ = read_string_map(buf, p, end)
    return MetadataRecord(name, data)


def parse_statistics(buf, body: int, end: int) -> StatisticsRecord:
    """The complete entries of its channel_message_counts only."""
    # message_count(8) schema(2) channel(4) attach(4) metadata(4) chunk(4) start(8) end(8)
    q = body + 42
    if q + 4 > end:
        raise MalformedData("statistics record too short")
    message_count = U64.unpack_from(buf, body)[0]
    start, stop = struct.unpack_from("<QQ", buf, body + 26)
    n = U32.unpack_from(buf, q)[0]
    q += 4
    counts = {}
    for i in range(min(n, end - q) // 10):
        cid, count = struct.unpack_from("<HQ", buf, q + 10 * i)
        counts[cid] = count
    return StatisticsRecord(message_count, start, stop, counts)


def parse_chunk_index(buf, body: int, end: int) -> ChunkIndexRecord:
    if end - body < 24:
        raise MalformedData("chunk index record too short")
    return ChunkIndexRecord(*struct.unpack_from("<QQQ", buf, body))


def parse_metadata_index(buf, body: int, end: int) -> MetadataIndexRecord:
    if end - body < 16:
        raise MalformedData("metadata index record too short")
    name, _ = read_string(buf, body + 16, end)
    return MetadataIndexRecord(U64.unpack_from(buf, body)[0], name)


_TOP_LEVEL_PARSERS = {OP_HEADER: parse_header, OP_SCHEMA: parse_schema, OP_CHANNEL: parse_channel,
                      OP_METADATA: parse_metadata, OP_STATISTICS: parse_statistics,
                      OP_CHUNK_INDEX: parse_chunk_index, OP_METADATA_INDEX: parse_metadata_index}


def chunk_fields(buf, body: int, stop: int) -> tuple[str, int, int, int, int]:
    """A Chunk record's ``(compression, records start, records length, uncompressed size, uncompressed crc)``,
    checked: its records within the record, a known compression, at most MAX_CHUNK_BYTES uncompressed (and
    as many as stored when uncompressed). MalformedData or UnsupportedFormat otherwise."""
    if stop - body < 40:
        raise MalformedData("chunk record too short")
    usize = U64.unpack_from(buf, body + 16)[0]
    crc = U32.unpack_from(buf, body + 24)[0]
    compression, q = read_string(buf, body + 28, stop)
    if q + 8 > stop:
        raise MalformedData("chunk record too short")
    rlen = U64.unpack_from(buf, q)[0]
    if rlen > stop - q - 8:
        raise MalformedData(f"a chunk declares {rlen} bytes of records, more than its record holds")
    if compression not in ("", "zstd", "lz4"):
        raise UnsupportedFormat(f"unsupported chunk compression {compression!r}")
    if usize > MAX_CHUNK_BYTES:
        raise MalformedData(f"a chunk declares {usize} bytes uncompressed, more than the reader's cap of "
                            f"{MAX_CHUNK_BYTES}")
    if compression == "" and usize != rlen:
        raise MalformedData(f"an uncompressed chunk declares {usize} bytes and holds {rlen}")
    return compression, q + 8, rlen, usize, crc


def message_indexes(buf, position: int, size: int) -> dict[int, np.ndarray] | None:
    """The message offsets per channel of the MessageIndex records from *position* on (those after a chunk),
    None if there is none."""
    indexes: dict | None = None
    r = position
    while r + RECORD_HEADER <= size and buf[r] == OP_MESSAGE_INDEX:
        ilen = U64.unpack_from(buf, r + 1)[0]
        if ilen > size - r - RECORD_HEADER or ilen < 6:
            break
        if indexes is None:
            indexes = {}
        cid = U16.unpack_from(buf, r + 9)[0]
        nbytes = U32.unpack_from(buf, r + 11)[0]
        nbytes = min(nbytes, ilen - 6) // 16 * 16
        pairs = np.frombuffer(buf, dtype="<u8", count=nbytes // 8, offset=r + 15).reshape(-1, 2)
        indexes[cid] = pairs[:, 1].astype(np.int64)   # (log time, offset) pairs
        r += RECORD_HEADER + ilen
    return indexes


def parse_chunk(buf, body: int, stop: int, size: int) -> ChunkRecord:
    """The chunk record ``buf[body - RECORD_HEADER:stop]``, with the MessageIndex records that follow it."""
    compression, records_at, records_length, usize, crc = chunk_fields(buf, body, stop)
    start_ns, end_ns = struct.unpack_from("<QQ", buf, body)
    return ChunkRecord(body - RECORD_HEADER, start_ns, end_ns, compression,
                       buf[records_at:records_at + records_length], usize, crc, message_indexes(buf, stop, size))


def decompress(compression: str, data, size: int) -> bytes:
    """A chunk's records, checked to be *size* bytes long (the size the chunk declares): neither codec may
    produce more, and no chunk may declare more than MAX_CHUNK_BYTES."""
    if size > MAX_CHUNK_BYTES:
        raise MalformedData(f"a chunk declares {size} bytes uncompressed, more than the reader's cap of "
                            f"{MAX_CHUNK_BYTES}")
    try:
        if compression == "":
            out = bytes(data)
        elif compression == "zstd":
            declared = zstandard.frame_content_size(data)  # the frame's own size is allocated: it must agree
            if declared not in (-1, size):
                raise MalformedData(f"chunk does not decompress to the {size} bytes it declares: its frame "
                                    f"holds {declared}")
            out = zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        elif compression == "lz4":
            decompressor = lz4.frame.LZ4FrameDecompressor()
            out = decompressor.decompress(bytes(data), max_length=size)
            if not decompressor.eof:
                raise MalformedData(f"chunk decompresses to more than the {size} bytes it declares")
        else:
            raise UnsupportedFormat(f"unsupported chunk compression {compression!r}")
    except (zstandard.ZstdError, RuntimeError) as error:  # lz4 raises RuntimeError for a corrupt frame
        raise MalformedData(f"chunk does not decompress: {error}") from None
    if len(out) != size:
        raise MalformedData(f"chunk decompressed to {len(out)} bytes, expected {size}")
    return out


def chunk_data(chunk: ChunkRecord, verify_crc: bool = False) -> bytes:
    """A chunk's decompressed records (checked against its CRC too with *verify_crc*)."""
    raw = decompress(chunk.compression, chunk.records, chunk.uncompressed_size)
    if verify_crc and chunk.crc and zlib.crc32(raw) != chunk.crc:
        raise MalformedData("chunk CRC mismatch")
    return raw


def decompress_batch(chunks: list[ChunkRecord], verify_crc: bool) -> tuple[bytes, list]:
    """Thread-pool job: decompress chunks and join them into one padded buffer.

    Returns the buffer and per chunk ``(chunk, start in the buffer or None, length, the error)``.
    """
    parts, infos = [], []
    base = 0
    for chunk in chunks:
        try:
            raw = chunk_data(chunk, verify_crc)
        except Exception as exc:
            infos.append((chunk, None, 0, exc))
            continue
        parts.append(raw)
        infos.append((chunk, base, len(raw), None))
        base += len(raw)
    parts.append(b"\x00" * 16)   # lets 8-byte word views run past the last record
    return b"".join(parts), infos


# ---------------------------------------------------------------------------
# what a reader says about a file
# ---------------------------------------------------------------------------
def _why(exc: BaseException) -> str:
    return str(exc) if isinstance(exc, (MalformedData, UnsupportedFormat)) else f"{type(exc).__name__}: {exc}"


class Warnings:
    """What the readers say about a damaged or cut file: the one set of texts, passed to *say* (which keeps
    each text once)."""

    def __init__(self, path: str, say: Callable[[str], None]):
        self.path = path
        self.say = say

    def unreadable_chunk(self, exc: BaseException) -> None:
        self.say(f"{self.path}: skipped an unreadable chunk ({_why(exc)})")

    def malformed_record(self, op: int, offset: int | None, exc: BaseException) -> None:
        where = "in a chunk" if offset is None else f"at byte {offset}"
        self.say(f"{self.path}: skipped a malformed record (opcode {op:#x}) {where}: {_why(exc)}")

    def chunk_cut(self) -> None:
        self.say(f"{self.path}: a chunk ends in the middle of a record; read the records before it")

    def index_not_used(self, indexes: dict | None) -> None:
        why = "no message index (file cut after it?)" if indexes is None else "an inconsistent message index"
        self.say(f"{self.path}: a chunk had {why}; walked it record by record")

    def incomplete(self, reached: int, size: int) -> None:
        self.say(f"{self.path}: file is incomplete (no summary/footer; truncated at byte {reached} of {size}), "
                 f"e.g. the recorder was killed; read every complete chunk")

    def unreadable_metadata(self, offset: int, exc: BaseException) -> None:
        self.say(f"{self.path}: skipped an unreadable metadata record at byte {offset}: {_why(exc)}")

    def undeclared(self, messages: int) -> None:
        if messages:
            self.say(f"{self.path}: skipped {messages} messages of undeclared channels")

    def nothing_readable(self, warnings: list[str], records: str) -> str:
        """The one line for a file with nothing readable (*records*: what would have been)."""
        why = f"; {warnings[0].removeprefix(self.path + ': ')}" if warnings else ""
        return f"{self.path}: no readable data (MCAP header present but no complete {records}{why})"


def file_size(path: str) -> int:
    """The size of a recording that can be opened and is not empty; RecordingError otherwise."""
    try:
        size = os.path.getsize(path)
    except OSError as exc:
        raise RecordingError(f"{path}: cannot open ({exc.strerror or exc})") from None
    if size == 0:
        raise RecordingError(f"{path}: empty file, not an MCAP recording")
    return size


# ---------------------------------------------------------------------------
# the file
# ---------------------------------------------------------------------------
@dataclass
class Summary:
    """The records of a file's summary section."""
    schemas: list[SchemaRecord]
    channels: list[ChannelRecord]
    statistics: StatisticsRecord | None
    chunk_indexes: list[ChunkIndexRecord]
    metadata_indexes: list[MetadataIndexRecord]


class McapFile:
    """An MCAP file mapped read-only (a context manager). RecordingError if it cannot be read as MCAP at all."""

    def __init__(self, path: str, say: Callable[[str], None]):
        self.path = path
        self.warnings = Warnings(path, say)
        self.size = file_size(path)
        try:
            with open(path, "rb") as f:
                self._mmap = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        except (OSError, ValueError) as exc:
            raise RecordingError(f"{path}: cannot map file ({exc})") from None
        self.buf = memoryview(self._mmap)
        if self.size < len(MAGIC) or bytes(self.buf[:len(MAGIC)]) != MAGIC:
            self.close()
            raise RecordingError(f"{path}: not an MCAP file (bad magic bytes)")
        self.complete = False   # set by scan
        self.reached = len(MAGIC)

    def close(self) -> None:
        try:
            self.buf.release()
            self._mmap.close()
        except BufferError:
            pass   # a view still refers to it; closed when collected

    def __enter__(self) -> McapFile:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- summary and index use ------------------------------------------------
    def summary_span(self) -> tuple[int, int] | None:
        """``(summary start, footer position)`` of a file with a well-formed footer, else None."""
        buf, size = self.buf, self.size
        footer = size - len(MAGIC) - RECORD_HEADER - _FOOTER_LENGTH
        if size < 2 * len(MAGIC) + RECORD_HEADER + _FOOTER_LENGTH or bytes(buf[size - len(MAGIC):size]) != MAGIC:
            return None
        if buf[footer] != OP_FOOTER or U64.unpack_from(buf, footer + 1)[0] != _FOOTER_LENGTH:
            return None
        start = U64.unpack_from(buf, footer + RECORD_HEADER)[0]
        if not len(MAGIC) <= start <= footer:
            return None
        return start, footer

    def summary(self, strict: bool) -> Summary | None:
        """The summary section's records, None without a well-formed footer. A malformed record raises with
        *strict*, else it is passed over."""
        span = self.summary_span()
        if span is None:
            return None
        found = Summary([], [], None, [], [])
        lists = {SchemaRecord: found.schemas, ChannelRecord: found.channels, ChunkIndexRecord: found.chunk_indexes,
                 MetadataIndexRecord: found.metadata_indexes}
        for op, body, stop in walk(self.buf, *span):
            parser = _TOP_LEVEL_PARSERS.get(op)
            try:
                record = parser and parser(self.buf, body, stop)
            except READ_ERRORS:
                if strict:
                    raise
                continue
            if isinstance(record, StatisticsRecord):
                found.statistics = record
            elif type(record) in lists:
                lists[type(record)].append(record)
        return found

    def record_at(self, offset: int, opcode: int) -> tuple[int, int]:
        """``(body, stop)`` of the record with *opcode* at *offset* (an index's word for it); MalformedData if
        no whole record of that kind is there."""
        op, body, stop = next(walk(self.buf, offset, self.size), (None, 0, 0)) if offset >= len(MAGIC) \
            else (None, 0, 0)
        if op != opcode:
            raise MalformedData(f"no whole {'chunk' if opcode == OP_CHUNK else 'metadata'} record there")
        return body, stop

    def chunk_at(self, offset: int) -> ChunkRecord:
        body, stop = self.record_at(offset, OP_CHUNK)
        return parse_chunk(self.buf, body, stop, self.size)

    def metadata_at(self, offset: int) -> MetadataRecord:
        body, stop = self.record_at(offset, OP_METADATA)
        return parse_metadata(self.buf, body, stop)

    def indexed_message_counts(self) -> dict[int, int]:
        """Messages per channel according to the top-level MessageIndex records (a quick pass over the
        top-level records, a few per chunk)."""
        buf = self.buf
        counts: dict[int, int] = {}
        for op, body, stop in walk(buf, len(MAGIC), self.size):
            if op == OP_MESSAGE_INDEX and stop - body >= 6:
                cid = U16.unpack_from(buf, body)[0]
                counts[cid] = counts.get(cid, 0) + min(U32.unpack_from(buf, body + 2)[0], stop - body - 6) // 16
            elif op in (OP_DATA_END, OP_FOOTER):
                break
        return counts

    # -- the scan: recovery --------------------------------------------------
    def scan(self) -> Iterator:
        """The top-level records from the start, in file order, up to the footer or the first record cut short:
        header, schema, channel, metadata, statistics, chunk and message records (others are passed over). A
        malformed record or chunk is skipped with a warning. Afterwards ``complete`` says whether the file ends
        in a well-formed footer after its DataEnd, and :meth:`say_if_incomplete` says so if not."""
        buf, size = self.buf, self.size
        seen_data_end = seen_footer = False
        for op, body, stop in walk(buf, len(MAGIC), size):
            self.reached = stop
            try:
                if op == OP_CHUNK:
                    yield parse_chunk(buf, body, stop, size)
                elif op == OP_MESSAGE:
                    yield MessageRecord(buf, body - RECORD_HEADER, stop)
                elif op in (OP_HEADER, OP_SCHEMA, OP_CHANNEL, OP_METADATA, OP_STATISTICS):
                    yield _TOP_LEVEL_PARSERS[op](buf, body, stop)
                elif op == OP_DATA_END:
                    seen_data_end = True
                elif op == OP_FOOTER:
                    seen_footer = True
                    break
            except READ_ERRORS as exc:
                if op == OP_CHUNK:
                    self.warnings.unreadable_chunk(exc)
                else:
                    self.warnings.malformed_record(op, body - RECORD_HEADER, exc)
        self.complete = (seen_footer and seen_data_end and self.reached + len(MAGIC) == size
                         and bytes(buf[size - len(MAGIC):size]) == MAGIC)

    def say_if_incomplete(self) -> None:
        if not self.complete:
            self.warnings.incomplete(self.reached, self.size)

    # -- inside a chunk --------------------------------------------------------
    def chunk_records(self, raw, start: int = 0, end: int | None = None, say_cut: bool = True) -> Iterator:
        """The schema, channel and message records of decompressed chunk records ``raw[start:end]``, up to the
        first one cut short (with *say_cut* a warning; ``chunk_reached`` is where the walk stopped); a malformed
        one is skipped with a warning."""
        end = len(raw) if end is None else end
        self.chunk_reached = start
        for op, body, stop in walk(raw, start, end):
            self.chunk_reached = stop
            try:
                if op == OP_MESSAGE:
                    yield MessageRecord(raw, body - RECORD_HEADER, stop)
                elif op in (OP_SCHEMA, OP_CHANNEL):
                    yield _TOP_LEVEL_PARSERS[op](raw, body, stop)
            except READ_ERRORS as exc:
                self.warnings.malformed_record(op, None, exc)
        if say_cut and self.chunk_reached != end:
            self.warnings.chunk_cut()

    def message_offsets(self, data, base: int, end: int, indexes: dict | None,
                        learn: Callable, declared: Callable[[int], bool]) -> dict[int, np.ndarray]:
        """Offsets in *data* of the message records per channel, of the decompressed chunk ``data[base:end]``.

        Taken from the chunk's message index when it is consistent: every offset inside the chunk, the schema and
        channel records (passed to *learn*) end where the first message starts, every channel is *declared*, and
        the last indexed record ends exactly at the chunk's end (like mcap's indexed reader, a well-formed index
        is trusted). Otherwise the chunk is walked record by record, with a warning.
        """
        clen = end - base
        if indexes:
            offsets, consistent = {}, True
            for cid, relative in indexes.items():
                if len(relative) and (relative.min() < 0 or relative.max() + MESSAGE_HEADER > clen):
                    consistent = False
                    break
                if len(relative):
                    offsets[cid] = np.sort(relative) + base
            if consistent and offsets:
                first = min(int(v[0]) for v in offsets.values())
                for record in self.chunk_records(data, base, first, say_cut=False):
                    if not isinstance(record, MessageRecord):
                        learn(record)
                last = max(int(v[-1]) for v in offsets.values())
                tail = U64.unpack_from(data, last + 1)[0] + RECORD_HEADER + last
                if self.chunk_reached == first and all(declared(cid) for cid in offsets) and tail == end:
                    return offsets
        self.warnings.index_not_used(indexes)
        found: dict[int, list] = {}
        for record in self.chunk_records(data, base, end):
            if isinstance(record, MessageRecord):
                found.setdefault(record.channel_id, []).append(record.offset)
            else:
                learn(record)
        return {cid: np.asarray(v, dtype=np.int64) for cid, v in found.items()}
