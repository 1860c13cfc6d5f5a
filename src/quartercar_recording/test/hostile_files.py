"""Hostile MCAP files made from a small valid recording by patching bytes (tests of the readers' bounds)."""
import contextlib
import struct
import types

import zstandard

from quartercar_recording import mcap_chunks, synthetic

OP_CHUNK, OP_SCHEMA, OP_MESSAGE = 0x06, 0x03, 0x05
_HEADER = struct.Struct("<BQ")


def top_level_records(data: bytes):
    """(opcode, position, length) of each top-level record, after the magic."""
    p = 8
    while p + 9 <= len(data):
        op, length = _HEADER.unpack_from(data, p)
        yield op, p, length
        if op == 0x02:   # footer
            return
        p += 9 + length


def _first_chunk(data: bytes) -> int:
    return next(p for op, p, _ in top_level_records(data) if op == OP_CHUNK)


def _records_field(data: bytes, chunk: int) -> int:
    """Position of a chunk's records_length field (after start, end, size, crc and the compression string)."""
    body = chunk + 9
    n = struct.unpack_from("<I", data, body + 28)[0]
    return body + 32 + n


@contextlib.contextmanager
def _zstd_frames_without_content_size():
    """The writer's zstd frames without their content size, as a streaming compressor writes them: a reader
    that trusts the chunk's declared size then allocates all of it."""
    saved = mcap_chunks.zstandard
    compressor = zstandard.ZstdCompressor(write_content_size=False)
    mcap_chunks.zstandard = types.SimpleNamespace(compress=compressor.compress)
    try:
        yield
    finally:
        mcap_chunks.zstandard = saved


def write_valid(path: str, compression: str = "zstd", steps: int = 400, close: bool = True,
                content_size: bool = True) -> bytes:
    """A small valid recording (steps of the synthetic run in 16 KiB chunks), and its bytes."""
    with contextlib.nullcontext() if content_size else _zstd_frames_without_content_size():
        synthetic.write_synthetic_recording(path, steps, chunk_size_bytes=16 * 1024, compression=compression,
                                            close=close)
    with open(path, "rb") as f:
        return f.read()


def corrupt_zstd_chunk(data: bytes) -> bytes:
    """The first chunk's compressed records overwritten in their middle (lengths unchanged)."""
    out = bytearray(data)
    field = _records_field(out, _first_chunk(out))
    rlen = struct.unpack_from("<Q", out, field)[0]
    start = field + 8 + rlen // 4
    out[start:start + rlen // 2] = b"\xa5" * (rlen // 2)
    return bytes(out)


def huge_records_length(data: bytes) -> bytes:
    """The first chunk's records_length is 2^40."""
    out = bytearray(data)
    struct.pack_into("<Q", out, _records_field(out, _first_chunk(out)), 1 << 40)
    return bytes(out)


def huge_uncompressed_size(data: bytes, size: int = 2 << 30) -> bytes:
    """Every chunk declares *size* bytes uncompressed (in its record; the summary's chunk indexes too)."""
    out = bytearray(data)
    for op, p, _ in top_level_records(out):
        if op == OP_CHUNK:
            struct.pack_into("<Q", out, p + 9 + 16, size)
    return bytes(out)


def huge_message_length(data: bytes, which: int = 1) -> bytes:
    """In an uncompressed recording: message record *which* of the first chunk declares 2^40 bytes (the
    synthetic run's second message is the first /plant/joint_states)."""
    out = bytearray(data)
    field = _records_field(out, _first_chunk(out))
    rlen = struct.unpack_from("<Q", out, field)[0]
    p, stop = field + 8, field + 8 + rlen
    while p < stop:
        op, length = _HEADER.unpack_from(out, p)
        if op == OP_MESSAGE:
            if which == 0:
                struct.pack_into("<Q", out, p + 1, 1 << 40)
                return bytes(out)
            which -= 1
        p += 9 + length
    raise AssertionError("no message record in the first chunk")


def garbage_schemas(data: bytes) -> bytes:
    """The summary's schema texts overwritten with junk of the same length (the readers take the summary's
    schemas first; the copies inside the compressed chunks stay as they were)."""
    out = bytearray(data)

    def patch(p: int) -> None:
        body = p + 9
        name_len = struct.unpack_from("<I", out, body + 2)[0]
        q = body + 6 + name_len
        enc_len = struct.unpack_from("<I", out, q)[0]
        q += 4 + enc_len
        n = struct.unpack_from("<I", out, q)[0]
        out[q + 4:q + 4 + n] = (b"}{ garbage ]]\n" * (n // 14 + 1))[:n]

    for op, p, _ in list(top_level_records(out)):
        if op == OP_SCHEMA:
            patch(p)
    return bytes(out)
