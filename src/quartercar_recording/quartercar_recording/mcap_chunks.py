"""A chunked MCAP writer whose per-message cost is one ``struct.pack``.

Why not :class:`mcap.writer.Writer` alone: its ``add_message`` builds a ``Message``
dataclass, packs it field by field into a ``BytesIO`` and updates its statistics in
Python, and a lockstep recorder writes 8 messages a step, on the same two cores as the
loop it records. Here a message is one ``struct.pack`` and one ``bytearray`` append
(the figures: the package README, "Why our own chunk writer").

Everything else is mcap's: every record except Message and MessageIndex (one
``struct.pack`` per chunk and channel, the index being a flat list) is written with
:mod:`mcap.records`, and the layout is mcap 1.6's ``Writer`` with its defaults
(chunked; the schemas and channels in the chunk where they were registered and
again in the summary; message indexes after each chunk; chunk and metadata
indexes, statistics, summary offsets; CRCs of the chunks and of the summary; no
data-section CRC). A test writes the same records through both writers and
compares the files byte for byte.

No rclpy import here. The caller decides when a chunk closes (``flush_chunk``).
"""
from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass

from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.writer import MCAP0_MAGIC

try:  # mcap's own optional compressors
    import zstandard
except ImportError:  # pragma: no cover - installed with mcap here
    zstandard = None
try:
    import lz4.frame
except ImportError:  # pragma: no cover
    lz4 = None

COMPRESSIONS = ("zstd", "lz4", "")
# opcode, record length, channel id, sequence, log time, publish time; then the data
_MESSAGE = struct.Struct("<BQHIQQ")
_MESSAGE_BODY = _MESSAGE.size - 9  # after opcode and length
_MESSAGE_OPCODE = int(Opcode.MESSAGE)
_MESSAGE_INDEX_OPCODE = int(Opcode.MESSAGE_INDEX)


@dataclass(frozen=True)
class ClosedChunk:
    """A chunk taken out of the writer, to be written: its records, each channel's flat (log time, offset)
    index, its log time span."""
    data: bytearray
    index: dict[int, list[int]]
    start_time: int
    end_time: int


class McapChunkWriter:
    """Writes an MCAP file to ``stream`` (anything with ``write`` and ``tell``)."""

    def __init__(self, stream, compression: str = "zstd"):
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression must be one of {COMPRESSIONS}, got {compression!r}")
        if (compression == "zstd" and zstandard is None) or (compression == "lz4" and lz4 is None):
            raise ValueError(f"compression {compression!r} needs its Python package installed")
        self._stream = stream
        self._compression = compression
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self.channel_message_counts: dict[int, int] = {}  # closed chunks only; in order of first message
        self.message_count = 0
        self.message_start_time = 0
        self.message_end_time = 0
        self._metadata_count = 0
        # the open chunk: its records, each channel's log time, offset, log time, offset..., its time span
        self._chunk = bytearray()
        self._index: dict[int, list[int]] = {}
        self.chunk_start_time = self.chunk_end_time = 0

    # -- records outside the chunks ----------------------------------------------
    def start(self, profile: str, library: str) -> None:
        builder = RecordBuilder()
        Header(profile=profile, library=library).write(builder)
        self._stream.write(MCAP0_MAGIC + builder.end())

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        builder = RecordBuilder()
        Metadata(name=name, metadata=data).write(builder)
        record = builder.end()
        self._metadata_indexes.append(MetadataIndex(offset=self._stream.tell(), length=len(record), name=name))
        self._metadata_count += 1
        self._stream.write(record)

    # -- records in the open chunk -------------------------------------------------
    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas.append(schema)
        self._append_record(schema)
        return schema.id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict[str, str]) -> int:
        channel = Channel(id=len(self._channels) + 1, topic=topic, message_encoding=message_encoding,
                          schema_id=schema_id, metadata=metadata)
        self._channels.append(channel)
        self._append_record(channel)
        return channel.id

    def _append_record(self, record) -> None:
        builder = RecordBuilder()
        record.write(builder)
        self._chunk += builder.end()

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int) -> None:
        """Times are uint64 ns, the sequence a uint32 and channel_id a registered channel: the caller checks."""
        chunk = self._chunk
        index = self._index.get(channel_id)
        if index is None:
            if not self._index:
                self.chunk_start_time = self.chunk_end_time = log_time
            index = self._index[channel_id] = []
        index += (log_time, len(chunk))
        chunk += _MESSAGE.pack(_MESSAGE_OPCODE, _MESSAGE_BODY + len(data), channel_id, sequence, log_time,
                               publish_time)
        chunk += data
        if log_time < self.chunk_start_time:
            self.chunk_start_time = log_time
        elif log_time > self.chunk_end_time:
            self.chunk_end_time = log_time

    @property
    def chunk_messages(self) -> bool:
        return bool(self._index)

    @property
    def chunk_size(self) -> int:
        """Uncompressed bytes of the open chunk (its schema and channel records too)."""
        return len(self._chunk)

    def flush_chunk(self) -> None:
        """Write the open chunk and its message indexes; a chunk with no message stays open."""
        closed = self.close_chunk()
        if closed is not None:
            self.write_chunk(closed)

    def close_chunk(self) -> ClosedChunk | None:
        """Take the open chunk out of the writer (None when it holds no message) and open a new one. Its
        write_chunk may run on another thread, while messages go on into the new chunk; chunks are written
        in the order they were closed, and nothing else may write to the stream meanwhile."""
        if not self._index:
            return None
        closed = ClosedChunk(self._chunk, self._index, self.chunk_start_time, self.chunk_end_time)
        self._chunk = bytearray()
        self._index = {}
        return closed

    def write_chunk(self, closed: ClosedChunk) -> None:
        """Compress a closed chunk and write it with its message indexes (one stream write)."""
        data = closed.data
        if self._compression == "zstd":
            compressed = zstandard.compress(data)  # releases the GIL: another thread steps meanwhile
        elif self._compression == "lz4":
            compressed = lz4.frame.compress(data)
        else:
            compressed = bytes(data)
        chunk = Chunk(compression=self._compression, data=compressed, message_start_time=closed.start_time,
                      message_end_time=closed.end_time, uncompressed_crc=zlib.crc32(data),
                      uncompressed_size=len(data))
        builder = RecordBuilder()
        chunk.write(builder)
        chunk_start = self._stream.tell()
        chunk_length = builder.count
        offsets = {}
        indexes = []
        position = chunk_start + chunk_length
        for channel_id, flat in closed.index.items():
            # MessageIndex: channel id, byte length of the pairs, then the (log time, offset) pairs
            record = struct.pack(f"<BQHI{len(flat)}Q", _MESSAGE_INDEX_OPCODE, 6 + 8 * len(flat), channel_id,
                                 8 * len(flat), *flat)
            offsets[channel_id] = position
            position += len(record)
            indexes.append(record)
            count = len(flat) // 2
            self.channel_message_counts[channel_id] = self.channel_message_counts.get(channel_id, 0) + count
            self.message_count += count
        index_bytes = b"".join(indexes)
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=closed.start_time, message_end_time=closed.end_time,
            chunk_start_offset=chunk_start, chunk_length=chunk_length, message_index_offsets=offsets,
            message_index_length=len(index_bytes), compression=self._compression,
            compressed_size=len(compressed), uncompressed_size=len(data)))
        if len(self._chunk_indexes) == 1:
            self.message_start_time = closed.start_time
        else:
            self.message_start_time = min(self.message_start_time, closed.start_time)
        self.message_end_time = max(self.message_end_time, closed.end_time)
        self._stream.write(builder.end() + index_bytes)

    # -- the end ------------------------------------------------------------------
    def finish(self) -> None:
        """Close the open chunk; write DataEnd, the summary, the footer and the closing magic."""
        self.flush_chunk()
        builder = RecordBuilder()
        DataEnd(data_section_crc=0).write(builder)
        self._stream.write(builder.end())
        summary_start = self._stream.tell()
        statistics = Statistics(
            message_count=self.message_count, schema_count=len(self._schemas), channel_count=len(self._channels),
            attachment_count=0, metadata_count=self._metadata_count, chunk_count=len(self._chunk_indexes),
            message_start_time=self.message_start_time, message_end_time=self.message_end_time,
            channel_message_counts=self.channel_message_counts)
        groups = [(Opcode.SCHEMA, self._schemas), (Opcode.CHANNEL, self._channels),
                  (Opcode.STATISTICS, [statistics]), (Opcode.CHUNK_INDEX, self._chunk_indexes),
                  (Opcode.ATTACHMENT_INDEX, []), (Opcode.METADATA_INDEX, self._metadata_indexes)]
        summary = RecordBuilder()
        offsets = []
        for opcode, records in groups:
            group_start = summary.count
            for record in records:
                record.write(summary)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + group_start,
                                         group_length=summary.count - group_start))
        summary_offset_start = summary_start + summary.count
        for offset in offsets:
            offset.write(summary)
        data = summary.end()
        # The summary CRC covers the footer's fields before the CRC itself (MCAP spec, Footer).
        footer_prefix = struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start, summary_offset_start)
        footer = Footer(summary_start=summary_start, summary_offset_start=summary_offset_start,
                        summary_crc=zlib.crc32(footer_prefix, zlib.crc32(data)))
        builder = RecordBuilder()
        footer.write(builder)
        self._stream.write(data + builder.end() + MCAP0_MAGIC)
