"""MCAP records as the fast reader sees them: opcodes, the Message record layout, parsers and chunk decompression.

Every parser takes a buffer (an mmap's memoryview or bytes) and byte positions and copies only the fields it
returns; a record that runs past its end raises :class:`MalformedData`. This module is where every reader of the
package bounds what a file declares: :func:`walk` never goes past the buffer it is given (the file, a record, a
chunk), :func:`chunk_fields` refuses a chunk whose records run past it or that declares more than
:data:`MAX_CHUNK_BYTES`, and :func:`decompress` never produces more than the chunk declares. The fast reader
(:mod:`.reader`) and the player (:mod:`.player`) walk files with them; :mod:`.cdr_columns` decodes the messages.
No rclpy and no mcap import here.
"""

import struct
import zlib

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
CHUNK_RECORDS = (OP_SCHEMA, OP_CHANNEL, OP_MESSAGE)   # what the spec allows inside a chunk
# Message record: opcode(1) length(8) channel(2) sequence(4) log time(8) publish time(8), then the data,
# which for CDR starts with the 4-byte encapsulation header. Byte positions from the record's start:
MESSAGE_HEADER = 31
LOG_TIME_AT = 15
PUBLISH_TIME_AT = 23
CDR_HEADER_AT = 31
CDR_BODY_AT = 35

# Decompressed bytes per numpy batch: ~2 MB keeps the per-batch temporaries in cache (fastest between 0.5
# and 16 MB).
BATCH_BYTES = 2 << 20

U16 = struct.Struct("<H")
MESSAGE_FIELDS = struct.Struct("<HIQQ")   # channel, sequence, log time, publish time
U32 = struct.Struct("<I")
U64 = struct.Struct("<Q")
_FOOTER_LENGTH = 20   # summary start(8) summary offset start(8) summary CRC(4)


class MalformedData(Exception):
    """A record or CDR payload is malformed."""


class UnsupportedFormat(Exception):
    """A compression, schema or encoding the reader does not support."""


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
def parse_header(buf, body: int, end: int) -> tuple[str, str]:
    """Header record: ``(profile, library)``."""
    profile, q = read_string(buf, body, end)
    library, _ = read_string(buf, q, end)
    return profile, library


def parse_schema(buf, body: int, end: int) -> tuple[int, str, str, bytes]:
    """Schema record: ``(schema id, name, encoding, data)``."""
    sid = U16.unpack_from(buf, body)[0]
    name, p = read_string(buf, body + 2, end)
    encoding, p = read_string(buf, p, end)
    if p + 4 > end:
        raise MalformedData("schema data beyond record")
    n = U32.unpack_from(buf, p)[0]
    if p + 4 + n > end:
        raise MalformedData("schema data beyond record")
    return sid, name, encoding, bytes(buf[p + 4:p + 4 + n])


def parse_channel(buf, body: int, end: int) -> tuple[int, int, str, str]:
    """Channel record: ``(channel id, schema id, topic, message encoding)``; its metadata is not read."""
    cid, sid = struct.unpack_from("<HH", buf, body)
    topic, p = read_string(buf, body + 4, end)
    encoding, _ = read_string(buf, p, end)
    return cid, sid, topic, encoding


def parse_metadata(buf, body: int, end: int) -> tuple[str, dict[str, str]]:
    """Metadata record: ``(name, {key: value})``."""
    name, p = read_string(buf, body, end)
    data, _ = read_string_map(buf, p, end)
    return name, data


def parse_statistics(buf, body: int, end: int) -> dict[int, int]:
    """Statistics record: messages per channel id (the complete entries of its channel_message_counts)."""
    # message_count(8) schema(2) channel(4) attach(4) metadata(4) chunk(4) start(8) end(8)
    q = body + 42
    if q + 4 > end:
        raise MalformedData("statistics record too short")
    n = U32.unpack_from(buf, q)[0]
    q += 4
    counts = {}
    for i in range(min(n, end - q) // 10):
        cid, count = struct.unpack_from("<HQ", buf, q + 10 * i)
        counts[cid] = count
    return counts


def summary_span(buf, size: int) -> tuple[int, int] | None:
    """``(summary start, footer position)`` of a file with a well-formed footer, else None."""
    footer = size - 8 - RECORD_HEADER - _FOOTER_LENGTH
    if size < 8 + RECORD_HEADER + _FOOTER_LENGTH + 8 or bytes(buf[size - 8:size]) != MAGIC:
        return None
    if buf[footer] != OP_FOOTER or U64.unpack_from(buf, footer + 1)[0] != _FOOTER_LENGTH:
        return None
    start = U64.unpack_from(buf, footer + RECORD_HEADER)[0]
    if not 8 <= start <= footer:
        return None
    return start, footer


def count_indexed(buf, size: int) -> dict[int, int]:
    """Messages per channel according to the top-level MessageIndex records.

    A quick pass over the top-level records (a few per chunk), so that the output columns can be allocated
    once, at their final size.
    """
    counts: dict[int, int] = {}
    for op, body, stop in walk(buf, 8, size):
        if op == OP_MESSAGE_INDEX and stop - body >= 6:
            cid = U16.unpack_from(buf, body)[0]
            counts[cid] = counts.get(cid, 0) + min(U32.unpack_from(buf, body + 2)[0], stop - body - 6) // 16
        elif op in (OP_DATA_END, OP_FOOTER):
            break
    return counts


def parse_chunk(buf, body: int, stop: int, size: int):
    """A Chunk record and the MessageIndex records that follow it.

    Returns ``(compression, records, uncompressed_size, uncompressed_crc, indexes, end)``: ``records`` is the
    (compressed) slice of *buf*, ``indexes`` maps channel id -> int64 message offsets in the decompressed
    chunk (None when no MessageIndex follows), ``end`` is the position after the last MessageIndex.
    """
    compression, q, rlen, usize, crc = chunk_fields(buf, body, stop)
    indexes: dict | None = None
    r = stop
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
    return compression, buf[q:q + rlen], usize, crc, indexes, r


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


def parse_message(buf, body: int, stop: int) -> tuple[int, int, int, int, bytes]:
    """Message record: ``(channel id, sequence, log time, publish time, data)``."""
    if stop - body < MESSAGE_FIELDS.size:
        raise MalformedData("message record too short")
    return (*MESSAGE_FIELDS.unpack_from(buf, body), bytes(buf[body + MESSAGE_FIELDS.size:stop]))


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


def decompress_batch(items) -> tuple[bytes, list]:
    """Thread-pool job: decompress chunks and join them into one padded buffer.

    *items* are ``(compression, records, uncompressed_size, crc, indexes, verify_crc)``. Returns the buffer
    and per chunk ``(start in the buffer or None, length, indexes, error text)``.
    """
    parts, infos = [], []
    base = 0
    for compression, data, size, crc, indexes, verify in items:
        try:
            raw = decompress(compression, data, size)
            if verify and crc and zlib.crc32(raw) != crc:
                raise MalformedData("chunk CRC mismatch")
        except Exception as exc:
            infos.append((None, 0, indexes, f"{type(exc).__name__}: {exc}"))
            continue
        parts.append(raw)
        infos.append((base, len(raw), indexes, ""))
        base += len(raw)
    parts.append(b"\x00" * 16)   # lets 8-byte word views run past the last record
    return b"".join(parts), infos
