"""rosbag2-compatible MCAP writer (profile ``ros2``) with a bounded crash loss.

Built on :class:`~quartercar_recording.mcap_chunks.McapChunkWriter` (mcap's records and
file layout, a cheaper per-message path: see that module).  What it adds:

* one ``ros2msg`` Schema per message type, one ``cdr`` Channel per topic with
  the channel metadata rosbag2 writes (``offered_qos_profiles``,
  ``topic_type_hash``);
* a ``rosbag2`` Metadata record (key ``serialized_metadata``: the BagMetadata
  YAML, version 9 as in Jazzy) written at close, like rosbag2's
  ``update_metadata``;
* crash safety: the file is written through an *unbuffered* OS file, so each
  chunk reaches the kernel the moment it is closed; a SIGKILL later loses only
  the chunk still open.  A chunk is closed when it exceeds
  ``chunk_size_bytes`` (uncompressed) or when its messages span more than
  ``max_chunk_duration_ns`` of log time, whichever comes first.

Sizing of the default chunk (why 512 KiB): one 1 kHz step of this project is
~0.9 kB of records (JointState x2 joints 147 B, Imu 347 B, Float64/Clock 43 B
each, road/actuator JointStates 90-105 B; record = 31 B header + CDR), i.e.
~0.9 MB/s of data.  512 KiB therefore closes a chunk about every 0.55 s of a
full-rate run; the 1 s time bound covers slower/lighter runs.  Loss after a
SIGKILL is thus at most 1 s of log time of data, typically half of that.

With ``background=True`` (the recorder node's choice) a closed chunk is compressed and written on a worker
thread, one chunk in flight at a time and in order, so the recording thread goes on meanwhile: zstd releases
the GIL, and in a composed realtime run that thread also steps the plant.

No rclpy import here.
"""

import errno
import os
from collections.abc import Iterable
from concurrent.futures import Future, ThreadPoolExecutor

from . import schemas
from .mcap_chunks import McapChunkWriter

PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
DEFAULT_CHUNK_SIZE_BYTES = 512 * 1024
DEFAULT_MAX_CHUNK_DURATION_NS = 1_000_000_000
LIBRARY = "quartercar_recording/0.1.0"

_UINT64_END = 2**64

# rmw's "infinite" duration, as rosbag2 prints it (RMW_DURATION_INFINITE).
_INFINITE = (9223372036, 854775807)

_COMPRESSION = {"zstd": "zstd", "lz4": "lz4", "none": "", "": "", None: ""}  # ours -> the Chunk record's


class WriterError(ValueError):
    """Invalid use of :class:`Ros2McapWriter` (bad argument, closed file...)."""


# A recorder that finds its disk full exits with this code (ENOSPC's number): its log is on that disk too, so
# the code is what tells the one who started it.
DISK_FULL_EXIT_CODE = errno.ENOSPC


class DiskFullError(WriterError):
    """The recording's file system is full: "no space left on PATH"."""


def _disk_full(path: str, error: OSError) -> Exception:
    return DiskFullError(f"no space left on {path}") if error.errno == errno.ENOSPC else error


def qos_profiles_yaml(reliability: str = "reliable", durability: str = "volatile",
                      history: str = "keep_last", depth: int = 1000) -> str:
    """The ``offered_qos_profiles`` YAML rosbag2 (metadata version 9, Jazzy) writes.

    A YAML list with one profile; policy names are rmw's strings
    (``reliable``/``best_effort``, ``volatile``/``transient_local``,
    ``keep_last``/``keep_all``), durations are ``{sec, nsec}`` with rmw's
    infinite value, as ``rosbag2_storage::serialize_rclcpp_qos_vector`` emits.
    """
    allowed = {
        "reliability": ("reliable", "best_effort", "system_default", "unknown"),
        "durability": ("volatile", "transient_local", "system_default", "unknown"),
        "history": ("keep_last", "keep_all", "system_default", "unknown"),
    }
    values = {"reliability": reliability, "durability": durability, "history": history}
    for key, value in values.items():
        if value not in allowed[key]:
            raise WriterError(f"{key} must be one of {allowed[key]}, got {value!r}")
    if not isinstance(depth, int) or depth < 0:
        raise WriterError(f"depth must be a non-negative int, got {depth!r}")
    sec, nsec = _INFINITE

    def duration(name: str) -> str:
        return f"  {name}:\n    sec: {sec}\n    nsec: {nsec}\n"

    return (
        f"- history: {history}\n"
        f"  depth: {depth}\n"
        f"  reliability: {reliability}\n"
        f"  durability: {durability}\n"
        + duration("deadline")
        + duration("lifespan")
        + "  liveliness: automatic\n"
        + duration("liveliness_lease_duration")
        + "  avoid_ros_namespace_conventions: false"
    )


def _indent(text: str, spaces: int) -> str:
    pad = " " * spaces
    return "\n".join(pad + line if line else line for line in text.splitlines())


def _yaml_str(value: str) -> str:
    # Double-quoted YAML scalar: safe for any topic/type/path text.
    escaped = value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
    return f'"{escaped}"'


class _OsFile:
    """Minimal unbuffered binary file: every ``write`` is an ``os.write``.

    The chunk writer only writes to its stream when a chunk (or a metadata
    record, or the summary) is complete, so passing this object means a closed
    chunk is in the kernel page cache immediately and survives a SIGKILL.
    """

    def __init__(self, path: str, fsync: bool = False):
        self.path = path
        try:
            self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        except OSError as error:
            raise _disk_full(path, error) from None
        self._pos = 0
        self._fsync = fsync
        self.bytes_written = 0

    def write(self, data) -> int:
        view = memoryview(data)
        total = len(view)
        try:
            while view:
                written = os.write(self._fd, view)
                view = view[written:]
        except OSError as error:
            raise _disk_full(self.path, error) from None
        self._pos += total
        self.bytes_written = self._pos
        return total

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        if self._fsync:
            try:
                os.fsync(self._fd)
            except OSError as error:
                raise _disk_full(self.path, error) from None

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


class Ros2McapWriter:
    """Write a rosbag2-compatible MCAP file.

    >>> with Ros2McapWriter('/tmp/run.mcap') as w:          # doctest: +SKIP
    ...     ch = w.add_topic('/plant/joint_states', 'sensor_msgs/msg/JointState')
    ...     w.write(ch, log_time_ns, publish_time_ns, cdr_bytes)
    """

    def __init__(self, path: str, chunk_size_bytes: int = DEFAULT_CHUNK_SIZE_BYTES,
                 compression: str | None = "zstd",
                 max_chunk_duration_ns: int | None = DEFAULT_MAX_CHUNK_DURATION_NS,
                 fsync: bool = False, ros_distro: str | None = None, background: bool = False):
        if compression not in _COMPRESSION:
            raise WriterError(f"compression must be 'zstd', 'lz4' or 'none', got {compression!r}")
        if not isinstance(chunk_size_bytes, int) or chunk_size_bytes <= 0:
            raise WriterError(f"chunk_size_bytes must be a positive int, got {chunk_size_bytes!r}")
        if max_chunk_duration_ns is not None and max_chunk_duration_ns <= 0:
            raise WriterError("max_chunk_duration_ns must be positive or None")
        directory = os.path.dirname(os.path.abspath(path))
        os.makedirs(directory, exist_ok=True)
        self.path = path
        self.chunk_size_bytes = chunk_size_bytes
        self.max_chunk_duration_ns = max_chunk_duration_ns
        self.ros_distro = ros_distro or os.environ.get("ROS_DISTRO") or "jazzy"
        self._file = _OsFile(path, fsync=fsync)
        # Chunk boundaries are ours: closed on size or on log-time span, whichever comes first.
        self._writer = McapChunkWriter(self._file, compression=_COMPRESSION[compression])
        self._writer.start(profile=PROFILE, library=LIBRARY)
        self._schema_ids: dict[str, int] = {}
        self._definition_cache: dict[str, str] = {}
        self._topics: dict[str, int] = {}
        self._channel_info: dict[int, dict] = {}
        self._counts: dict[int, int] = {}
        self._closed = False
        self._flusher = ThreadPoolExecutor(1, thread_name_prefix="mcap-chunks") if background else None
        self._in_flight: Future | None = None  # the chunk being written on the worker

    # -- setup -------------------------------------------------------------
    def add_schema(self, type_name: str, definition: str | None = None) -> int:
        """Schema id for *type_name* (``pkg/msg/Type``); registered once."""
        self._check_open()
        type_name = schemas.normalize_type_name(type_name)
        if type_name not in self._schema_ids:
            if definition is None:
                definition = schemas.message_definition(type_name, self._definition_cache)
            self._schema_ids[type_name] = self._writer.register_schema(
                name=type_name, encoding=SCHEMA_ENCODING, data=definition.encode("utf-8"))
        return self._schema_ids[type_name]

    def add_topic(self, topic: str, type_name: str, offered_qos_profiles_yaml: str = "",
                  definition: str | None = None) -> int:
        """Register *topic* with messages of *type_name*; returns the channel id."""
        self._check_open()
        if not isinstance(topic, str) or not topic:
            raise WriterError(f"topic must be a non-empty string, got {topic!r}")
        type_name = schemas.normalize_type_name(type_name)
        if topic in self._topics:
            channel_id = self._topics[topic]
            if self._channel_info[channel_id]["type"] != type_name:
                raise WriterError(
                    f"topic {topic} already registered with type "
                    f"{self._channel_info[channel_id]['type']}, not {type_name}")
            return channel_id
        schema_id = self.add_schema(type_name, definition)
        type_hash = schemas.type_hash(type_name)
        metadata = {"offered_qos_profiles": offered_qos_profiles_yaml,
                    "topic_type_hash": type_hash}
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding=MESSAGE_ENCODING, schema_id=schema_id,
            metadata=metadata)
        self._topics[topic] = channel_id
        self._channel_info[channel_id] = {
            "topic": topic, "type": type_name, "qos": offered_qos_profiles_yaml,
            "hash": type_hash}
        self._counts[channel_id] = 0
        return channel_id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Write an MCAP Metadata record (written straight to the data section)."""
        self._check_open()
        if not isinstance(name, str):
            raise WriterError(f"metadata name must be a string, got {name!r}")
        if not isinstance(data, dict) or not all(
                isinstance(k, str) and isinstance(v, str) for k, v in data.items()):
            raise WriterError(f"metadata {name!r} must be a dict of str -> str")
        self._wait_for_chunk()  # a record straight to the stream: after the chunk in flight
        self._writer.add_metadata(name, dict(data))

    # -- data --------------------------------------------------------------
    def write(self, channel_id: int, log_time_ns: int, publish_time_ns: int,
              cdr_bytes: bytes) -> None:
        """Append one serialized (CDR) message."""
        # Once per recorded message (8 a step in lockstep): checks, a count, the chunk writer's one pack.
        if self._closed:
            raise WriterError(f"{self.path}: write after close")
        count = self._counts.get(channel_id)
        if count is None:
            raise WriterError(f"unknown channel id {channel_id!r}")
        # MCAP times are uint64 ns: refuse before the chunk holds a record that cannot be written out.
        if not (0 <= log_time_ns < _UINT64_END and 0 <= publish_time_ns < _UINT64_END):
            raise WriterError(f"message times must be in 0..2^64-1 ns, got log time {log_time_ns}, "
                              f"publish time {publish_time_ns}")
        writer = self._writer
        writer.add_message(channel_id, log_time_ns, cdr_bytes, publish_time_ns, count & 0xFFFFFFFF)
        self._counts[channel_id] = count + 1
        if writer.chunk_size > self.chunk_size_bytes or (
                self.max_chunk_duration_ns is not None
                and writer.chunk_end_time - writer.chunk_start_time >= self.max_chunk_duration_ns):
            self.flush_chunk()

    def flush_chunk(self) -> None:
        """Close the open chunk now (no-op when it holds no message); in the background, once the previous
        one is written."""
        if self._closed or not self._writer.chunk_messages:
            return
        closed = self._writer.close_chunk()
        self._wait_for_chunk()
        if self._flusher is None:
            self._write_chunk(closed)
        else:
            self._in_flight = self._flusher.submit(self._write_chunk, closed)

    def _write_chunk(self, closed) -> None:
        self._writer.write_chunk(closed)  # the chunk and its message indexes, in one os.write
        self._file.flush()                # fsync, if asked for

    def _wait_for_chunk(self) -> None:
        """Until the chunk in flight is written; its error, if any, is raised here."""
        in_flight, self._in_flight = self._in_flight, None
        if in_flight is not None:
            in_flight.result()

    # -- state -------------------------------------------------------------
    @property
    def message_counts(self) -> dict[str, int]:
        return {info["topic"]: self._counts[cid] for cid, info in self._channel_info.items()}

    @property
    def bytes_written(self) -> int:
        """Bytes already handed to the OS (closed chunks, metadata, summary)."""
        return self._file.bytes_written

    @property
    def open_chunk_bytes(self) -> int:
        return self._writer.chunk_size if self._writer.chunk_messages else 0

    @property
    def closed(self) -> bool:
        return self._closed

    def topics(self) -> Iterable[str]:
        return list(self._topics)

    # -- finish ------------------------------------------------------------
    def _bag_metadata_yaml(self) -> str:
        # Called once every chunk is closed: the writer's statistics cover every message.
        start = self._writer.message_start_time
        duration = self._writer.message_end_time - start
        total = sum(self._counts.values())
        file_name = os.path.basename(self.path)
        topic_entries = []
        for cid, info in self._channel_info.items():
            qos = info["qos"].strip()
            qos_yaml = ("\n" + _indent(qos, 8)) if qos else " []"
            topic_entries.append(
                "  - topic_metadata:\n"
                f"      name: {_yaml_str(info['topic'])}\n"
                f"      type: {_yaml_str(info['type'])}\n"
                f"      serialization_format: {MESSAGE_ENCODING}\n"
                f"      offered_qos_profiles:{qos_yaml}\n"
                f"      type_description_hash: {_yaml_str(info['hash'])}\n"
                f"    message_count: {self._counts[cid]}")
        topics = ("\n" + "\n".join(topic_entries)) if topic_entries else " []"
        return (
            'version: 9\n'
            'storage_identifier: mcap\n'
            f'duration:\n  nanoseconds: {duration}\n'
            f'starting_time:\n  nanoseconds_since_epoch: {start}\n'
            f'message_count: {total}\n'
            f'topics_with_message_count:{topics}\n'
            'compression_format: ""\n'
            'compression_mode: ""\n'
            f'relative_file_paths:\n  - {_yaml_str(file_name)}\n'
            'files:\n'
            f'  - path: {_yaml_str(file_name)}\n'
            f'    starting_time:\n      nanoseconds_since_epoch: {start}\n'
            f'    duration:\n      nanoseconds: {duration}\n'
            f'    message_count: {total}\n'
            'custom_data: {}\n'
            f'ros_distro: {self.ros_distro}\n')

    def close(self) -> None:
        """Close the last chunk, write the rosbag2 metadata and the summary."""
        if self._closed:
            return
        try:
            self.flush_chunk()
            self._wait_for_chunk()
            # Exactly the record rosbag2's MCAP plugin writes in update_metadata().
            self._writer.add_metadata("rosbag2", {
                "serialized_metadata": self._bag_metadata_yaml(),
                "ROS_DISTRO": self.ros_distro,
            })
            self._writer.finish()   # DataEnd, summary (+statistics), footer, magic
        finally:
            self._closed = True
            if self._flusher is not None:
                self._flusher.shutdown(wait=True)
            self._file.close()

    def __enter__(self) -> "Ros2McapWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close()

    def _check_open(self) -> None:
        if self._closed:
            raise WriterError(f"{self.path}: writer is closed")
