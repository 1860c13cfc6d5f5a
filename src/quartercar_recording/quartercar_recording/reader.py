"""Columnar numpy reader for rosbag2-style MCAP recordings (profile ``ros2``, CDR): :func:`read_recording`.

The file is read through :mod:`.mcap_file`, the package's one MCAP reader (records, summary, chunks, the
recovery of cut files and its warnings). Messages are never touched one by one on the main path: chunks are
decompressed in a thread pool (the codecs release the GIL) and joined into batches of about ``BATCH_BYTES``, the
message offsets of every channel come from the MessageIndex records that follow each chunk, and each channel's
messages of a batch are decoded into columns at once (:class:`.cdr_columns.ChannelDecoder`: layout templates,
vectorized). Chunks without a usable message index are walked record by record. A file without summary/footer
(e.g. after SIGKILL) is read up to its last complete chunk, with ``complete=False`` and a warning. The decode
rate is in docs/performance.md.

No rclpy import; numpy at the core.
"""

import os
from collections.abc import Iterable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from .cdr_columns import ChannelDecoder
from .mcap_file import (
    BATCH_BYTES,
    OP_MESSAGE,
    READ_ERRORS,
    ChannelRecord,
    ChunkRecord,
    HeaderRecord,
    McapFile,
    MessageRecord,
    MetadataRecord,
    RecordingError,
    SchemaRecord,
    StatisticsRecord,
    decompress_batch,
    file_size,
)

__all__ = ["Recording", "RecordingError", "file_size", "read_recording"]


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
        self.schemas: dict[int, SchemaRecord] = {}
        self.channels: dict[int, ChannelDecoder] = {}
        self.stats_counts: dict[int, int] | None = None
        self.expected: dict[int, int] = {}
        self.unknown_channel_messages = 0
        self.anything = False
        self.pending: list[ChunkRecord] = []   # chunks of the next batch, their uncompressed bytes
        self.pending_bytes = 0
        self.futures: list[Future] = []        # batches in the pool, in file order

    def warn(self, text: str) -> None:
        if text not in self.rec.warnings:
            self.rec.warnings.append(text)

    def wanted(self, channel: ChannelDecoder) -> bool:
        return self.topic_filter is None or channel.topic in self.topic_filter

    # -- records --------------------------------------------------------
    def learn(self, record) -> None:
        """A record other than a chunk or a message."""
        if isinstance(record, SchemaRecord):
            self.schemas.setdefault(record.id, record)
        elif isinstance(record, ChannelRecord):
            if record.id in self.channels:
                return
            channel = ChannelDecoder(record.id, record.topic, record.message_encoding,
                                     self.schemas.get(record.schema_id) if record.schema_id else None)
            if channel.mode == "times" and channel.reason:
                self.warn(f"{record.topic}: {channel.reason}; only log/publish times are read")
            self.channels[record.id] = channel
        elif isinstance(record, MetadataRecord):
            self.rec.metadata[record.name] = record.data
        elif isinstance(record, StatisticsRecord):
            self.stats_counts = record.channel_message_counts
        elif isinstance(record, HeaderRecord):
            self.rec.profile, self.rec.library = record.profile, record.library

    # -- main scan ------------------------------------------------------
    def run(self) -> Recording:
        with McapFile(self.path, self.warn) as mcap:
            summary = mcap.summary(strict=False)
            if summary is not None:
                for record in (*summary.schemas, *summary.channels, summary.statistics):
                    self.learn(record)
            self.expected = mcap.indexed_message_counts()
            with ThreadPoolExecutor(max_workers=self.threads) as pool:
                self.read_data(mcap, pool)
            self.rec.complete = mcap.complete
            mcap.say_if_incomplete()
            return self.finish(mcap)

    def read_data(self, mcap: McapFile, pool: ThreadPoolExecutor) -> None:
        """The records in file order: chunks decompressed in *pool*, a batch of them at a time."""
        for record in mcap.scan():
            try:
                if isinstance(record, ChunkRecord):
                    self.pending.append(record)
                    self.pending_bytes += record.uncompressed_size
                    if self.pending_bytes >= BATCH_BYTES:
                        self.submit(pool)
                        while len(self.futures) > self.threads:
                            self.process_batch(mcap, *self.futures.pop(0).result())
                elif isinstance(record, MessageRecord):
                    self.submit(pool)   # keep file order: finish queued chunks first (unchunked files)
                    self.process_batches(mcap)
                    self.toplevel_message(mcap.buf, record)
                else:
                    self.learn(record)
            except READ_ERRORS as exc:
                if isinstance(record, MessageRecord):
                    mcap.warnings.malformed_record(OP_MESSAGE, record.offset, exc)
                else:
                    mcap.warnings.unreadable_chunk(exc)
        self.submit(pool)
        self.process_batches(mcap)

    def submit(self, pool: ThreadPoolExecutor) -> None:
        if self.pending:
            self.futures.append(pool.submit(decompress_batch, self.pending, self.verify_crc))
            self.pending, self.pending_bytes = [], 0

    def process_batches(self, mcap: McapFile) -> None:
        futures, self.futures = self.futures, []
        for future in futures:
            self.process_batch(mcap, *future.result())

    # -- batches --------------------------------------------------------
    def toplevel_message(self, buf, record: MessageRecord) -> None:
        channel = self.channels.get(record.channel_id)
        if channel is None:
            self.unknown_channel_messages += 1
            return
        if not self.wanted(channel):
            return
        data = bytes(buf[record.offset:record.stop]) + b"\x00" * 16
        channel.add_rows(data, np.array([0], dtype=np.int64), np.array([record.stop - record.offset], dtype=np.int64),
                         self.expected.get(record.channel_id, 0), self.warn)

    def process_batch(self, mcap: McapFile, data: bytes, infos: list) -> None:
        per_channel: dict[int, list[np.ndarray]] = {}
        per_channel_end: dict[int, list[np.ndarray]] = {}
        for chunk, base, length, error in infos:
            if base is None:
                mcap.warnings.unreadable_chunk(error)
                continue
            self.anything = True
            self.rec.chunks_read += 1
            end = base + length
            offsets = mcap.message_offsets(data, base, end, chunk.indexes, self.learn, self.channels.__contains__)
            for cid, channel_offsets in offsets.items():
                per_channel.setdefault(cid, []).append(channel_offsets)
                per_channel_end.setdefault(cid, []).append(np.full(len(channel_offsets), end, np.int64))
        # Channels one after the other: in threads they gain nothing, the GIL-holding parts dominate once
        # decompression runs in the pool.
        for cid, parts in per_channel.items():
            channel = self.channels.get(cid)
            if channel is None:
                self.unknown_channel_messages += sum(len(x) for x in parts)
                continue
            if not self.wanted(channel):
                continue
            offsets = parts[0] if len(parts) == 1 else np.concatenate(parts)
            ends = per_channel_end[cid][0] if len(parts) == 1 else np.concatenate(per_channel_end[cid])
            channel.add_rows(data, offsets, ends, self.expected.get(cid, 0), self.warn)

    # -- result ---------------------------------------------------------
    def finish(self, mcap: McapFile) -> Recording:
        rec = self.rec
        for channel in self.channels.values():
            if not self.wanted(channel):
                continue
            cols = channel.columns(self.warn)
            total = channel.message_count
            topic = channel.topic if channel.topic not in rec.topics else f"{channel.topic}#{channel.id}"
            rec.topics[topic] = cols
            rec.types[topic] = channel.type
            rec.message_counts[topic] = total
            if channel.mode == "times":
                rec.undecoded.add(topic)
            rec.decode_stats[topic] = {"fast": total - channel.slow_messages if channel.mode == "fast" else 0,
                                       "slow": channel.slow_messages, "skipped": channel.bad_messages}
            if channel.bad_messages:
                self.warn(f"{channel.topic}: skipped {channel.bad_messages} malformed messages")
            if (rec.complete and self.stats_counts is not None
                    and self.stats_counts.get(channel.id, total) != total and not channel.bad_messages):
                self.warn(f"{channel.topic}: statistics say {self.stats_counts[channel.id]} messages, "
                          f"read {total}")
        mcap.warnings.undeclared(self.unknown_channel_messages)
        if not self.anything and not rec.topics and not rec.metadata:
            raise RecordingError(mcap.warnings.nothing_readable(rec.warnings, "chunk, channel or metadata record"))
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

