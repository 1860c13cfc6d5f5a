"""Fast numpy reader for rosbag2-style MCAP recordings (profile ``ros2``, CDR): :func:`read_recording`.

Why it exists: mcap-ros2-support decodes ~70k messages/s in Python, so a 1 h
1 kHz run (~21.6 M messages) would take minutes to analyse.  This reader
decodes millions of messages/s by never touching messages one by one:

1. walk the top-level MCAP records with ``struct`` (a few per chunk);
2. decompress each chunk (zstd/lz4, in a thread pool: the codecs release the
   GIL) and join several chunks into one ~2 MB batch buffer;
3. take the message offsets of every channel from the MessageIndex records
   that follow each chunk (a ``np.frombuffer`` each);
4. per channel, decode the batch's messages into columns
   (:class:`.cdr_columns.ChannelDecoder`: layout templates, vectorized).

Chunks without a usable message index are walked record by record.  Files
without summary/footer (e.g. after SIGKILL) are read up to the last complete
chunk, with ``complete=False`` and a warning.  The record parsers are in
:mod:`.mcap_records`, the per-message CDR walker in :mod:`.cdr_walker`.

No rclpy import; numpy at the core.
"""

import mmap
import os
import struct
from collections.abc import Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from .cdr_columns import ChannelDecoder
from .mcap_records import (
    BATCH_BYTES,
    MAGIC,
    MESSAGE_HEADER,
    OP_CHANNEL,
    OP_CHUNK,
    OP_DATA_END,
    OP_FOOTER,
    OP_HEADER,
    OP_MESSAGE,
    OP_METADATA,
    OP_SCHEMA,
    OP_STATISTICS,
    RECORD_HEADER,
    U16,
    U64,
    MalformedData,
    UnsupportedFormat,
    count_indexed,
    decompress_batch,
    parse_channel,
    parse_chunk,
    parse_header,
    parse_metadata,
    parse_schema,
    parse_statistics,
    summary_span,
    walk,
)


class RecordingError(ValueError):
    """Nothing readable in the file (or it is not an MCAP file)."""


def file_size(path: str) -> int:
    """The size of a recording that can be opened and is not empty; RecordingError otherwise."""
    try:
        size = os.path.getsize(path)
    except OSError as exc:
        raise RecordingError(f"{path}: cannot open ({exc.strerror or exc})") from None
    if size == 0:
        raise RecordingError(f"{path}: empty file, not an MCAP recording")
    return size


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
    # Topics whose messages could not be decoded (their columns are only log_time_ns and publish_time_ns).
    undecoded: set[str] = field(default_factory=set)

    @property
    def total_messages(self) -> int:
        return sum(self.message_counts.values())



class _Reader:
    def __init__(self, path: str, topics: Iterable[str] | None, verify_crc: bool,
                 threads: int):
        self.path = path
        self.topic_filter = set(topics) if topics is not None else None
        self.verify_crc = verify_crc
        self.threads = max(1, threads)
        self.rec = Recording(path=path)
        self.schemas: dict[int, tuple] = {}
        self.channels: dict[int, ChannelDecoder] = {}
        self.stats_counts: dict[int, int] | None = None
        self.expected: dict[int, int] = {}
        self.unknown_channel_messages = 0
        self.anything = False

    def warn(self, text: str) -> None:
        if text not in self.rec.warnings:
            self.rec.warnings.append(text)

    # -- records --------------------------------------------------------
    def handle_schema(self, buf, p: int, end: int) -> None:
        sid, name, encoding, data = parse_schema(buf, p, end)
        if sid not in self.schemas:
            self.schemas[sid] = (name, encoding, data)

    def handle_channel(self, buf, p: int, end: int) -> None:
        cid, sid, topic, encoding = parse_channel(buf, p, end)
        if cid in self.channels:
            return
        ch = ChannelDecoder(cid, topic, encoding, self.schemas.get(sid) if sid else None)
        if ch.mode == "times" and ch.reason:
            self.warn(f"{topic}: {ch.reason}; only log/publish times are read")
        self.channels[cid] = ch

    def handle_metadata(self, buf, p: int, end: int) -> None:
        name, data = parse_metadata(buf, p, end)
        self.rec.metadata[name] = data

    def walk_records(self, buf, start: int, end: int, messages: dict | None,
                     toplevel_ok: bool = False) -> int:
        """Walk records in ``buf[start:end]``; collect message offsets per channel.

        Returns the position where walking stopped (``end`` when complete).
        """
        reached = start
        for op, body, stop in walk(buf, start, end):
            try:
                if op == OP_MESSAGE:
                    if messages is not None and stop - body >= 22:
                        cid = U16.unpack_from(buf, body)[0]
                        messages.setdefault(cid, []).append(body - RECORD_HEADER)
                elif op == OP_SCHEMA:
                    self.handle_schema(buf, body, stop)
                elif op == OP_CHANNEL:
                    self.handle_channel(buf, body, stop)
                elif op == OP_METADATA and toplevel_ok:
                    self.handle_metadata(buf, body, stop)
            except (MalformedData, struct.error) as exc:
                self.warn(f"skipped a malformed record (opcode {op:#x}): {exc}")
            reached = stop
        return reached

    # -- main scan ------------------------------------------------------
    def read_summary(self, buf, size: int) -> None:
        """Schemas/channels/statistics from the summary section, if any."""
        span = summary_span(buf, size)
        if span is None:
            return
        for op, body, stop in walk(buf, *span):
            try:
                self.toplevel_record(op, buf, body, stop)
            except (MalformedData, struct.error):
                pass

    def run(self) -> Recording:
        size = file_size(self.path)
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
        self.expected = count_indexed(buf, size)
        p = 8
        seen_footer = seen_data_end = False
        pending: list = []
        pending_bytes = 0
        futures = []
        pool = ThreadPoolExecutor(max_workers=self.threads)
        try:
            for op, body, stop in walk(buf, 8, size):
                try:
                    if op == OP_CHUNK:
                        # The MessageIndex records that follow belong to this chunk (the walk passes over them).
                        compression, records, usize, crc, indexes, _ = parse_chunk(buf, body, stop, size)
                        pending.append((compression, records, usize, crc, indexes, self.verify_crc))
                        pending_bytes += usize
                        if pending_bytes >= BATCH_BYTES:
                            futures.append(pool.submit(decompress_batch, pending))
                            pending, pending_bytes = [], 0
                            while len(futures) > self.threads:
                                self.process_batch(*futures.pop(0).result())
                    elif op == OP_MESSAGE:
                        # Keep file order: finish queued chunks first (unchunked files).
                        if pending:
                            futures.append(pool.submit(decompress_batch, pending))
                            pending, pending_bytes = [], 0
                        for fut in futures:
                            self.process_batch(*fut.result())
                        futures = []
                        self.toplevel_message(buf, body - RECORD_HEADER, stop)
                    elif op == OP_FOOTER:
                        seen_footer = True
                    else:
                        seen_data_end |= self.toplevel_record(op, buf, body, stop)
                except (MalformedData, UnsupportedFormat, struct.error, ValueError) as exc:
                    self.warn(f"skipped an unreadable chunk ({exc})" if op == OP_CHUNK else
                              f"skipped a malformed record (opcode {op:#x}) at byte {body - RECORD_HEADER}: {exc}")
                p = stop
                if seen_footer:
                    break
            if pending:
                futures.append(pool.submit(decompress_batch, pending))
            for fut in futures:
                self.process_batch(*fut.result())
        finally:
            pool.shutdown(wait=True)

        self.rec.complete = (seen_footer and seen_data_end and p + 8 == size
                             and bytes(buf[size - 8:size]) == MAGIC)
        if not self.rec.complete:
            self.warn(f"{self.path}: file is incomplete (no summary/footer; truncated at "
                      f"byte {p} of {size}), e.g. the recorder was killed; read every "
                      f"complete chunk")
        return self.finish()

    def toplevel_record(self, op: int, buf, body: int, stop: int) -> bool:
        """Read a top-level record other than a chunk, a message or the footer; True for DataEnd."""
        if op == OP_SCHEMA:
            self.handle_schema(buf, body, stop)
        elif op == OP_CHANNEL:
            self.handle_channel(buf, body, stop)
        elif op == OP_METADATA:
            self.handle_metadata(buf, body, stop)
        elif op == OP_STATISTICS:
            self.stats_counts = parse_statistics(buf, body, stop)
        elif op == OP_HEADER:
            self.rec.profile, self.rec.library = parse_header(buf, body, stop)
        return op == OP_DATA_END

    # -- batches --------------------------------------------------------
    def toplevel_message(self, buf, p: int, stop: int) -> None:
        cid = U16.unpack_from(buf, p + 9)[0]
        ch = self.channels.get(cid)
        if ch is None:
            self.unknown_channel_messages += 1
            return
        if self.topic_filter is not None and ch.topic not in self.topic_filter:
            return
        data = bytes(buf[p:stop]) + b"\x00" * 16
        ch.add_rows(data, np.array([0], dtype=np.int64), np.array([stop - p], dtype=np.int64),
                    self.expected.get(cid, 0), self.warn)

    def process_batch(self, data: bytes, infos: list) -> None:
        per_channel: dict[int, list[np.ndarray]] = {}
        per_channel_end: dict[int, list[np.ndarray]] = {}
        for base, clen, indexes, error in infos:
            if base is None:
                self.warn(f"skipped an unreadable chunk ({error})")
                continue
            self.anything = True
            self.rec.chunks_read += 1
            end = base + clen
            offsets = self.chunk_offsets(data, base, end, indexes)
            for cid, offs in offsets.items():
                per_channel.setdefault(cid, []).append(offs)
                per_channel_end.setdefault(cid, []).append(np.full(len(offs), end, np.int64))
        # Channels one after the other: in threads they gain nothing, the GIL-holding parts dominate once
        # decompression runs in the pool.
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
            ch.add_rows(data, offs, ends, self.expected.get(cid, 0), self.warn)

    def chunk_offsets(self, data, base: int, end: int, indexes: dict | None):
        """Absolute message offsets per channel for one chunk of *data*."""
        clen = end - base
        if indexes:
            good = {}
            ok = True
            for cid, rel in indexes.items():
                if len(rel) and (rel.min() < 0 or rel.max() + MESSAGE_HEADER > clen):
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
                tail = U64.unpack_from(data, last + 1)[0] + RECORD_HEADER + last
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

    # -- result ---------------------------------------------------------
    def finish(self) -> Recording:
        rec = self.rec
        for ch in self.channels.values():
            if self.topic_filter is not None and ch.topic not in self.topic_filter:
                continue
            cols = ch.columns(self.warn)
            total = ch.message_count
            topic = ch.topic if ch.topic not in rec.topics else f"{ch.topic}#{ch.id}"
            rec.topics[topic] = cols
            rec.types[topic] = ch.type
            rec.message_counts[topic] = total
            if ch.mode == "times":
                rec.undecoded.add(topic)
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
            why = f"; {rec.warnings[0].removeprefix(self.path + ': ')}" if rec.warnings else ""
            raise RecordingError(
                f"{self.path}: no readable data (MCAP header present but no complete chunk, "
                f"channel or metadata record{why})")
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

