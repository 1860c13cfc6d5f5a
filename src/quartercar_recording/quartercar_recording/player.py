"""Replay logic without rclpy: a recording's raw messages in log-time order, and their timing.

* :func:`open_bag` opens an MCAP file (or a rosbag2 bag directory holding one).
  A complete file is read through its summary (the chunk index). A file
  without a usable summary, such as a recorder that was killed, is read by a
  streaming scan that recovers every complete chunk (and loose message record)
  up to the first truncated or corrupt record. Either way the file is read by
  :mod:`.mcap_file`, the package's one MCAP reader, which bounds every size the
  file declares; a damaged chunk is skipped with a warning.
* :meth:`Bag.messages` yields ``(topic, type_name, log_time_ns, data)`` in log-time
  order, where ``data`` is the serialized CDR payload as recorded.
* :func:`inspect_bag` gives what ``ros2 bag info`` prints: files, size, per-topic
  types and counts, start and end.
* :class:`Schedule` is the playback clock: message *i* is due at
  ``start_wall + (t_i - t_0) / rate``.

Problems that leave nothing readable raise :class:`BagError`, a
:class:`~quartercar_recording.reader.RecordingError`, with a one-line message.
"""
from __future__ import annotations

import heapq
import os
from collections import namedtuple
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

from quartercar_common import contract
from quartercar_common.yaml_file import load_yaml_text

from .mcap_file import (
    MESSAGE_HEADER,
    READ_ERRORS,
    ChannelRecord,
    ChunkRecord,
    McapFile,
    MessageRecord,
    MetadataRecord,
    RecordingError,
    SchemaRecord,
    Warnings,
    chunk_data,
)

CLOCK_TOPIC = contract.CLOCK

RawMessage = tuple[str, str, int, bytes]   # topic, type name, log time [ns], CDR bytes


class BagError(RecordingError):
    """Nothing playable in the file (missing, empty, not MCAP, no readable record)."""


# ---------------------------------------------------------------------------
# timing
# ---------------------------------------------------------------------------
def due_time_ns(log_time_ns: int, first_log_time_ns: int, start_wall_ns: int,
                rate: float) -> int:
    """Wall time at which a message recorded at *log_time_ns* is due.

    ``start_wall + (t_i - t_0) / rate``; messages before *first_log_time_ns*
    are due at once (at ``start_wall``).
    """
    if not rate > 0:
        raise ValueError(f"rate must be > 0, got {rate!r}")
    offset = max(0, int(log_time_ns) - int(first_log_time_ns))
    return int(start_wall_ns) + int(round(offset / rate))


@dataclass
class Schedule:
    """The playback clock of one pass through a recording.

    ``due_ns(t)`` is when (on the same wall clock as *start_wall_ns*, e.g.
    ``time.monotonic_ns()``) the message recorded at log time *t* is due;
    ``playback_time_ns(now)`` is the inverse: the recorded time being played
    at wall time *now* (for ``--clock``).
    """
    first_log_time_ns: int
    start_wall_ns: int
    rate: float = 1.0
    paused_at_ns: int | None = None     # wall time of the pause, while paused

    def __post_init__(self) -> None:
        if not self.rate > 0:
            raise ValueError(f"rate must be > 0, got {self.rate!r}")

    @property
    def paused(self) -> bool:
        return self.paused_at_ns is not None

    def due_ns(self, log_time_ns: int) -> int:
        return due_time_ns(log_time_ns, self.first_log_time_ns, self.start_wall_ns, self.rate)

    def playback_time_ns(self, wall_ns: int) -> int:
        if self.paused_at_ns is not None:   # the playback time stands still while paused
            wall_ns = min(wall_ns, self.paused_at_ns)
        return self.first_log_time_ns + int(max(0, wall_ns - self.start_wall_ns) * self.rate)

    def pause(self, wall_ns: int) -> None:
        if self.paused_at_ns is None:
            self.paused_at_ns = wall_ns

    def resume(self, wall_ns: int) -> None:
        """Go on from the paused playback time: what was due is due later by the time spent paused."""
        if self.paused_at_ns is not None:
            self.start_wall_ns += max(0, wall_ns - self.paused_at_ns)
            self.paused_at_ns = None


@dataclass(frozen=True)
class Window:
    """The recorded time span one pass plays, as rosbag2's player computes it.

    Messages before ``start_ns`` (the bag's start plus ``--start-offset``) are skipped, and the pass
    stops at the first message after ``until_ns`` (None: play to the end). ``--playback-duration``
    counts from ``start_ns``; with ``--playback-until-*`` too the later of the two ends wins; a
    duration of 0 plays nothing.
    """
    start_ns: int
    until_ns: int | None = None
    nothing: bool = False

    def stops_at(self, log_time_ns: int) -> bool:
        return self.nothing or (self.until_ns is not None and log_time_ns > self.until_ns)


def playback_window(bag_start_ns: int, start_offset_ns: int = 0, duration_ns: int | None = None,
                    until_ns: int | None = None) -> Window:
    """The :class:`Window` for a bag starting at *bag_start_ns* (rosbag2's configure_play_until_timestamp).

    *duration_ns* and *until_ns* None (or negative) mean unbounded; a negative offset is a ValueError.
    """
    if start_offset_ns < 0:
        raise ValueError(f"start offset must be >= 0, got {start_offset_ns} ns")
    start = int(bag_start_ns) + int(start_offset_ns)
    duration = None if duration_ns is None or duration_ns < 0 else int(duration_ns)
    until = None if until_ns is None or until_ns < 0 else int(until_ns)
    if duration is None and until is None:
        return Window(start)
    from_duration = 0 if duration == 0 else (start + duration if duration is not None else -1)
    end = max(from_duration, until if until is not None else -1)
    return Window(start, end, nothing=end == 0)


# ---------------------------------------------------------------------------
# arguments
# ---------------------------------------------------------------------------
def absolute_topic(name: str) -> str:
    return name if name.startswith("/") else "/" + name


def parse_remaps(rules: Iterable[str]) -> dict[str, str]:
    """``['/a:=/b', 'c:=d']`` -> ``{'/a': '/b', '/c': '/d'}``; ValueError names a bad rule."""
    remaps: dict[str, str] = {}
    for rule in rules or ():
        if not isinstance(rule, str) or rule.count(":=") != 1:
            raise ValueError(f"bad remap rule {rule!r}: expected 'from:=to'")
        source, target = (part.strip() for part in rule.split(":="))
        for part in (source, target):
            if not part or any(c.isspace() for c in part) or part.endswith("/") \
                    or "//" in part or part.startswith("~"):
                raise ValueError(f"bad remap rule {rule!r}: '{part}' is not a topic name")
        remaps[absolute_topic(source)] = absolute_topic(target)
    return remaps


def resolve_bag_path(path: str) -> str:
    """The .mcap file of *path*: the file itself, or the only/first .mcap in a bag directory."""
    path = os.fspath(path)
    if os.path.isdir(path):
        files = sorted(f for f in os.listdir(path) if f.endswith(".mcap"))
        if not files:
            raise BagError(f"{path}: bag directory holds no .mcap file")
        return os.path.join(path, files[0])
    if not os.path.exists(path):
        raise BagError(f"{path}: no such file or directory")
    return path


# ---------------------------------------------------------------------------
# the bag
# ---------------------------------------------------------------------------
@dataclass
class _ChunkEntry:
    offset: int          # file offset of the chunk record (its opcode byte)
    start_ns: int
    end_ns: int


_Message = namedtuple("_Message", "channel_id log_time data")   # a message to play; data: its CDR bytes


def _played(buf, record: MessageRecord) -> _Message:
    return _Message(record.channel_id, record.log_time, bytes(buf[record.offset + MESSAGE_HEADER:record.stop]))


@dataclass
class Bag:
    """An opened recording. Iterate :meth:`messages`; see the module doc."""
    path: str
    size: int
    complete: bool
    types: dict[str, str] = field(default_factory=dict)      # topic -> type name
    message_counts: dict[str, int] = field(default_factory=dict)
    start_ns: int | None = None
    end_ns: int | None = None
    warnings: list[str] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    # internal
    _channels: dict[int, ChannelRecord] = field(default_factory=dict, repr=False)
    _schemas: dict[int, SchemaRecord] = field(default_factory=dict, repr=False)
    _chunks: list[_ChunkEntry] = field(default_factory=list, repr=False)
    _loose: list[tuple[int, int, _Message]] = field(default_factory=list, repr=False)
    on_warning: object = field(default=None, repr=False)

    @property
    def total_messages(self) -> int:
        return sum(self.message_counts.values())

    @property
    def ros_distro(self) -> str:
        return self.metadata.get("rosbag2", {}).get("ROS_DISTRO", "") or "unknown"

    def type_name(self, channel: ChannelRecord) -> str:
        schema = self._schemas.get(channel.schema_id)
        return schema.name if schema is not None else ""

    def offered_qos_profiles(self, topic: str) -> str:
        """The topic's recorded ``offered_qos_profiles`` (rosbag2's channel metadata, YAML), '' if none."""
        for channel in self._channels.values():
            if channel.topic == topic:
                return channel.metadata.get("offered_qos_profiles", "")
        return ""

    def warn(self, text: str) -> None:
        """Keep a warning (once) and pass it on to ``on_warning``, which a player sets to say it while playing."""
        if text not in self.warnings:
            self.warnings.append(text)
            if self.on_warning is not None:
                self.on_warning(text)

    def messages(self, topics: Iterable[str] | None = None, start_ns: int | None = None) -> Iterator[RawMessage]:
        """``(topic, type_name, log_time_ns, data)`` in log-time order (file order on ties), from *start_ns* on.

        The chunks (of the summary's chunk index, or found by the scan) are merged by log time: a heap of
        chunks keyed by their first log time and of decoded messages, so that a chunk is decompressed only
        once the merge reaches its start time and memory holds just the chunks that overlap in time.
        """
        wanted = None if topics is None else {absolute_topic(t) for t in topics}
        heap: list = []
        for entry in self._chunks:
            if start_ns is None or entry.end_ns >= start_ns:
                heapq.heappush(heap, (entry.start_ns, entry.offset, -1, entry))
        for offset, index, message in self._loose:
            heapq.heappush(heap, (message.log_time, offset, index, message))
        unknown = 0
        with McapFile(self.path, self.warn) as mcap:
            while heap:
                _, offset, index, item = heapq.heappop(heap)
                if isinstance(item, _ChunkEntry):
                    for i, record in enumerate(self._chunk_records(mcap, item)):
                        if isinstance(record, _Message):
                            heapq.heappush(heap, (record.log_time, item.offset, i, record))
                        else:
                            self._learn(record)
                    continue
                channel = self._channels.get(item.channel_id)
                if channel is None:
                    unknown += 1
                elif (wanted is None or channel.topic in wanted) and (start_ns is None or item.log_time >= start_ns):
                    yield channel.topic, self.type_name(channel), item.log_time, item.data
            mcap.warnings.undeclared(unknown)

    @staticmethod
    def _chunk_records(mcap: McapFile, entry: _ChunkEntry) -> list:
        """The Schema, Channel and Message records of a chunk, up to the first one cut short; [] if the chunk
        is unreadable. Each problem is a warning."""
        try:
            raw = chunk_data(mcap.chunk_at(entry.offset))
        except READ_ERRORS as exc:
            mcap.warnings.unreadable_chunk(exc)
            return []
        return [_played(raw, record) if isinstance(record, MessageRecord) else record
                for record in mcap.chunk_records(raw)]

    def _learn(self, record: SchemaRecord | ChannelRecord) -> None:
        if isinstance(record, SchemaRecord):
            self._schemas.setdefault(record.id, record)
        elif isinstance(record, ChannelRecord):
            if record.id not in self._channels:
                self._channels[record.id] = record
                self.types.setdefault(record.topic, self.type_name(record))
                self.message_counts.setdefault(record.topic, 0)


def open_bag(path: str, count: bool = True) -> Bag:
    """Open *path* (an .mcap file or a bag directory) for playback or inspection.

    For an unfinished file, *count* decodes the recovered chunks once to count
    the messages per topic (and to learn the channels declared inside chunks).
    """
    path = resolve_bag_path(path)
    bag = Bag(path=path, size=0, complete=False)
    try:
        with McapFile(path, lambda text: bag.warn(text)) as mcap:
            bag.size = mcap.size
            try:
                if _read_summary(bag, mcap):
                    return bag
            except Exception:
                bag = Bag(path=path, size=mcap.size, complete=False)
            _scan(bag, mcap)
    except BagError:
        raise
    except RecordingError as exc:
        raise BagError(str(exc)) from None
    except OSError as exc:
        raise BagError(f"{path}: cannot open ({exc.strerror or exc})") from None
    if count:
        _count_scanned(bag)
    if not bag._channels and not bag._chunks and not bag._loose:
        raise BagError(Warnings(path, bag.warn).nothing_readable(bag.warnings, "chunk, channel or message record"))
    return bag


def _read_summary(bag: Bag, mcap: McapFile) -> bool:
    """Fill *bag* from the summary section; False if the file has no usable summary."""
    summary = mcap.summary(strict=True)
    if summary is None:
        return False
    for schema in summary.schemas:
        bag._schemas.setdefault(schema.id, schema)
    for channel in summary.channels:
        bag._channels.setdefault(channel.id, channel)
    stats = summary.statistics
    if stats is None or (stats.message_count and not summary.chunk_indexes):
        return False     # unchunked messages without index: let the scan order them
    for cid, channel in sorted(bag._channels.items()):
        bag.types.setdefault(channel.topic, bag.type_name(channel))
        bag.message_counts[channel.topic] = (bag.message_counts.get(channel.topic, 0)
                                             + stats.channel_message_counts.get(cid, 0))
    if stats.message_count:
        bag.start_ns, bag.end_ns = stats.message_start_time, stats.message_end_time
    for index in summary.chunk_indexes:
        if _checked_chunk(mcap, index.chunk_start_offset):
            bag._chunks.append(_ChunkEntry(index.chunk_start_offset, index.message_start_time,
                                           index.message_end_time))
    for index in summary.metadata_indexes:
        try:
            record = mcap.metadata_at(index.offset)
            bag.metadata[record.name] = dict(record.data)
        except READ_ERRORS as exc:
            mcap.warnings.unreadable_metadata(index.offset, exc)
    bag.complete = True
    return True


def _checked_chunk(mcap: McapFile, offset: int) -> bool:
    """Whether the chunk record at *offset* is whole and declares bounded sizes (its header only is read, so
    a damaged compressed payload shows when it is played); a warning if not."""
    try:
        mcap.chunk_at(offset)
        return True
    except READ_ERRORS as exc:
        mcap.warnings.unreadable_chunk(exc)
        return False


def _scan(bag: Bag, mcap: McapFile) -> None:
    """The recovery (:meth:`McapFile.scan`): chunk positions and loose records from the start."""
    for record in mcap.scan():
        if isinstance(record, ChunkRecord):
            bag._chunks.append(_ChunkEntry(record.offset, record.start_ns, record.end_ns))
        elif isinstance(record, (SchemaRecord, ChannelRecord)):
            bag._learn(record)
        elif isinstance(record, MessageRecord):
            bag._loose.append((record.offset, 0, _played(mcap.buf, record)))
        elif isinstance(record, MetadataRecord):
            bag.metadata[record.name] = dict(record.data)
    bag.complete = mcap.complete
    mcap.say_if_incomplete()


def _count_scanned(bag: Bag) -> None:
    counts: dict[str, int] = dict(bag.message_counts)
    start = end = None
    for topic, _type, log_time, _data in bag.messages():
        counts[topic] = counts.get(topic, 0) + 1
        start = log_time if start is None else min(start, log_time)
        end = log_time if end is None else max(end, log_time)
    for channel in bag._channels.values():
        counts.setdefault(channel.topic, 0)
        bag.types.setdefault(channel.topic, bag.type_name(channel))
    bag.message_counts = counts
    bag.start_ns, bag.end_ns = start, end


@dataclass
class TopicInfo:
    name: str
    type: str
    count: int
    serialization_format: str = "cdr"


@dataclass
class BagInfo:
    """What ``ros2 bag info`` shows."""
    files: list[str]
    bag_size: int
    storage_id: str
    ros_distro: str
    start_ns: int
    end_ns: int
    message_count: int
    topics: list[TopicInfo]
    complete: bool
    warnings: list[str]

    @property
    def duration_ns(self) -> int:
        return max(0, self.end_ns - self.start_ns)


def inspect_bag(path: str) -> BagInfo:
    bag = open_bag(path)
    encodings = {ch.topic: ch.message_encoding for ch in bag._channels.values()}
    topics = [TopicInfo(t, bag.types.get(t, ""), n, encodings.get(t, "cdr") or "cdr")
              for t, n in bag.message_counts.items()]
    return BagInfo(files=[bag.path], bag_size=bag.size, storage_id="mcap",
                   ros_distro=bag.ros_distro, start_ns=bag.start_ns or 0,
                   end_ns=bag.end_ns or 0, message_count=bag.total_messages, topics=topics,
                   complete=bag.complete, warnings=list(bag.warnings))


# ---------------------------------------------------------------------------
# what to play
# ---------------------------------------------------------------------------
def select_topics(bag: Bag, topics: Iterable[str] | None = None,
                  clock: bool = False, replay_clock: bool = False) -> tuple[list[str], list[str]]:
    """(topics to play, notes) for a bag, a topic filter (empty = all) and the clock option.

    Without *replay_clock* (``quartercar play``) the recorded /clock is skipped unless it is asked for by
    name and the player does not publish its own clock: replayed next to a running plant, a second /clock
    source would fight the plant's. With *replay_clock* (``ros2 bag play``) it is played like any topic,
    unless *clock* (the player's own /clock at a frequency) replaces it, as rosbag2 does.
    """
    notes: list[str] = []
    requested = [absolute_topic(t) for t in (topics or []) if t]
    if requested:
        missing = [t for t in requested if t not in bag.types]
        if missing:
            notes.append("not in the recording: " + ", ".join(missing))
        chosen = [t for t in requested if t in bag.types]
    else:
        chosen = list(bag.types)
    explicit_clock = CLOCK_TOPIC in requested
    if CLOCK_TOPIC in chosen and (clock or not (explicit_clock or replay_clock)):
        chosen.remove(CLOCK_TOPIC)
        notes.append("the recorded /clock is not republished"
                     + (" (the player publishes its own)" if clock else
                        " (name it in topics to replay it)"))
    return list(dict.fromkeys(chosen)), notes


# ---------------------------------------------------------------------------
# QoS of the publishers
# ---------------------------------------------------------------------------
INFINITE_DURATION = (9223372036, 854775807)   # rmw's RMW_DURATION_INFINITE as {sec, nsec}
QOS_DURATIONS = ("deadline", "lifespan", "liveliness_lease_duration")
QOS_POLICIES = ("history", "reliability", "durability", "liveliness")
QOS_VALUES = ("depth", "avoid_ros_namespace_conventions")
# rmw's enum values, which metadata before version 9 stores instead of the names
_POLICY_NUMBERS = {
    "history": {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"},
    "reliability": {0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown", 4: "best_available"},
    "durability": {0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown", 4: "best_available"},
    "liveliness": {0: "system_default", 1: "automatic", 3: "manual_by_topic", 4: "unknown", 5: "best_available"},
}
# what must match for two recorded offers to count as one (rosbag2's all_profiles_effectively_same)
_COMPATIBILITY = ("reliability", "durability", "deadline", "liveliness", "liveliness_lease_duration")


def _duration_ns(value) -> int | None:
    """{sec, nsec} -> ns; None for rmw's default (0) and infinite; ValueError with rosbag2's messages."""
    if not value:
        return None
    if not isinstance(value, dict) or "sec" not in value or "nsec" not in value:
        raise ValueError("Time overrides must include both seconds (sec) and nanoseconds (nsec).")
    sec, nsec = int(value["sec"]), int(value["nsec"])
    if (sec, nsec) == INFINITE_DURATION:
        return None
    ns = sec * 1_000_000_000 + nsec
    if ns < 0:
        raise ValueError("Time duration may not be a negative value.")
    return ns or None


def qos_policies(profile: dict, strict: bool = True) -> dict:
    """One QoS profile of rosbag2's YAML (short policy names or rmw numbers, durations as {sec, nsec}) as
    {policy: short name, duration: ns or None, depth: int}. *strict* (an overrides file): an unknown key or a
    negative value is a ValueError with ros2bag's message; else (recorded metadata) unknown keys are ignored."""
    if not isinstance(profile, dict):
        raise ValueError(f"Expected a mapping of QoS policies, got {profile!r}")
    out: dict = {}
    for key, value in profile.items():
        if key in QOS_DURATIONS:
            out[key] = _duration_ns(value)
        elif key in QOS_POLICIES:
            name = _POLICY_NUMBERS[key].get(value, value) if isinstance(value, int) else value
            if name not in _POLICY_NUMBERS[key].values():
                raise ValueError(f"Unknown {key} policy '{value}'")
            out[key] = name
        elif key in QOS_VALUES:
            if value < 0:
                raise ValueError(f"`{key}` may not be a negative value.")
            out[key] = value
        elif strict:
            raise ValueError(f"Unexpected key `{key}` for QoS profile.")
    return out


def adapted_offer(offered_qos_profiles_yaml: str) -> tuple[dict | None, str | None]:
    """(the policies to offer, a warning) for a topic's recorded offers, as rosbag2's player adapts them:
    no offers -> None (the default); all effectively the same -> the first one (history excluded: the player
    sets its own); mixed -> None with a warning (rosbag2 falls back to its default then)."""
    text = (offered_qos_profiles_yaml or "").strip()
    if not text:
        return None, None
    try:
        profiles = [qos_policies(p, strict=False) for p in (load_yaml_text(text, "offered_qos_profiles") or [])]
    except (ValueError, TypeError) as error:
        return None, f"unreadable offered_qos_profiles ({str(error).splitlines()[0]}): the default QoS is used"
    if not profiles:
        return None, None
    first = profiles[0]
    if any(any(p.get(k) != first.get(k) for k in _COMPATIBILITY) for p in profiles[1:]):
        return None, ("not all original publishers offered the same QoS profiles: the default publisher "
                      "offer is used")
    return {k: v for k, v in first.items() if k not in ("history", "depth")}, None


def adapted_request(offers: Iterable[tuple[str, str]]) -> tuple[str, str, str | None]:
    """``(reliability, durability, warning)`` a recorder requests of a topic whose publishers offer
    *offers* (``(reliability, durability)`` short names each), as rosbag2's recorder adapts its request
    (Rosbag2QoS::adapt_request_to_offers): reliable, and transient_local (a latched topic's history is then
    recorded), when every publisher offers it; else best_effort and volatile, which match every publisher,
    with a warning when only some offer the stronger policy."""
    offers = list(offers)
    reliable = sum(reliability == "reliable" for reliability, _ in offers)
    latched = sum(durability == "transient_local" for _, durability in offers)
    notes = []
    if 0 < reliable < len(offers):
        notes.append("some, not all, publishers offer reliable: falling back to best_effort, which connects "
                     "to all of them; some messages of the reliable ones may be dropped")
    if 0 < latched < len(offers):
        notes.append("some, not all, publishers offer transient_local: falling back to volatile, which connects "
                     "to all of them; previously published latched messages are not retrieved")
    return ("reliable" if offers and reliable == len(offers) else "best_effort",
            "transient_local" if offers and latched == len(offers) else "volatile",
            "; ".join(notes) or None)


def load_qos_overrides(mapping) -> dict[str, dict]:
    """``--qos-profile-overrides-path``'s YAML ({topic: profile}) checked and converted (qos_policies); the
    profile must give history and/or depth (rclpy's QoSProfile needs one). ValueError with ros2bag's text."""
    if not isinstance(mapping, dict):
        raise ValueError("The QoS profile overrides file must map topic names to QoS profiles")
    overrides = {}
    for topic, profile in mapping.items():
        policies = qos_policies(profile, strict=True)
        if "history" not in policies and "depth" not in policies:
            raise ValueError("Invalid QoSProfile: History and/or depth settings are required.")
        overrides[absolute_topic(str(topic))] = policies
    return overrides
