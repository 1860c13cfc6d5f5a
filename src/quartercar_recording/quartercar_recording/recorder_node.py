"""``recorder`` node: record topics as serialized CDR into a rosbag2-style MCAP.

Thin rclpy shell around :class:`~quartercar_recording.writer.Ros2McapWriter`:
raw subscriptions (no deserialisation), log time = reception time on the
node clock (sim time under ``use_sim_time``), a JSON status topic for
orchestrators, and SIGINT/SIGTERM that always finalize the file and exit 0.
Run by hand (``ros2 run``), it also ends when the plant reports its run finished
(``stop_after_run``): it waits for the run's last messages, closes the file and
exits 0; ``quartercar simulate`` stops it itself instead.
"""

import importlib
import json
import os
import sys
import time

import rclpy
from rcl_interfaces.msg import ParameterDescriptor, ParameterEvent
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_parameter_events
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState, TimeReference
from std_msgs.msg import Float64, String

from quartercar_common import contract, intra_process
from quartercar_common.cdr import read_clock
from quartercar_common.node_support import drive_sim_clock, run_node, shutdown
from quartercar_common.polling import ReaderWait, SelfTakenGroup, take_queued
from quartercar_common.run_endpoints import RunEndpoints, graph_publishers

from .loss import COUNTS_RECORD, FOREIGN_RECORD, SequenceGaps, counts_record
from .player import adapted_request
from .writer import (
    DEFAULT_CHUNK_SIZE_BYTES,
    DISK_FULL_EXIT_CODE,
    DiskFullError,
    Ros2McapWriter,
    WriterError,
    qos_profiles_yaml,
)

# Contract topics of the project and their types.
# Types of every loop topic (quarter, half and full car); the default topic list is the quarter car's.
CONTRACT_TOPICS: dict[str, str] = dict(contract.ALL_TOPIC_TYPES)
_MSG_CLASSES = {
    "rosgraph_msgs/msg/Clock": Clock, "sensor_msgs/msg/JointState": JointState,
    "sensor_msgs/msg/Imu": Imu, "std_msgs/msg/Float64": Float64,
    "std_msgs/msg/String": String,
}
STATUS_TOPIC = contract.RECORDER_STATUS
# Provenance arriving after start (an orchestrator asks the nodes for their parameters first).
METADATA_TOPIC = contract.RECORDER_METADATA
# The recorder takes its metadata and every message only from the publishers matched when the plant's first
# message of the run comes (run_endpoints.py); what others send is dropped and counted (FOREIGN_RECORD).
RUN_START_TOPICS = (contract.CLOCK, contract.PLANT_JOINT_STATES)
PARAMETER_CHANGES = contract.PARAMETER_CHANGES
PARAMETER_EVENTS = "/parameter_events"
STATUS_PERIOD_S = 0.1
PROGRESS_PERIOD_S = 0.02  # on sim time: /recorder/progress at most this often (a lockstep plant waits on it)
GRAPH_POLL_S = 0.2
NODE_CLOCK_UPDATE_NS = 10_000_000  # sim time between updates of the node clock from /clock
# After the plant's `finished`: its per-step topics' last samples may still be on their way (another reader each);
# a realtime run may have lost some, so the wait for them is bounded.
RUN_END_TOPICS = (contract.PLANT_JOINT_STATES, contract.PLANT_IMU, contract.PLANT_ROAD)
RUN_END_WAIT_S = 2.0

# As deep as the loop's writers (contract.LOOP_DEPTH, 5 s of a 1 kHz topic): a stall of the recorder
# or of Fast DDS (GC, disk, a peer's SIGKILL) is absorbed by the DDS history instead of dropping samples.
RECORD_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE,
                        history=HistoryPolicy.KEEP_LAST, depth=contract.LOOP_DEPTH)
STATUS_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL,
                        history=HistoryPolicy.KEEP_LAST, depth=1)


def _publish_time_ns(info) -> int:
    """The DDS sample's source timestamp = its publish time (0 if unknown)."""
    return info.get("source_timestamp", 0) if isinstance(info, dict) else 0


def _received_time_ns(info) -> int:
    """When the sample reached our reader (the sample info's received timestamp, as rosbag2 logs it; 0 if
    unknown). Not when a drain took it: a drain runs every few milliseconds."""
    return info.get("received_timestamp", 0) if isinstance(info, dict) else 0


def _sequence_number(info) -> int | None:
    """The writer's number of the sample (1, 2, 3...; None if unknown): its gaps are lost samples."""
    return info.get("publication_sequence_number") if isinstance(info, dict) else None


def _message_class(type_name: str):
    """Python message class for *type_name* (imported on demand)."""
    if type_name in _MSG_CLASSES:
        return _MSG_CLASSES[type_name]
    pkg, ns, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{ns}"), name)


def _policy_name(value) -> str:
    return getattr(value, "name", str(value)).lower()


def parse_metadata_json(text: str) -> dict[str, dict[str, str]]:
    """``'{"run": {"seed": 1}}'`` -> ``{'run': {'seed': '1'}}`` (values as strings)."""
    if not text:
        return {}
    try:
        doc = json.loads(text)
    except ValueError as exc:
        raise ValueError(f"metadata_json is not valid JSON ({exc})") from None
    if not isinstance(doc, dict) or not all(isinstance(v, dict) for v in doc.values()):
        raise ValueError("metadata_json must be a JSON object of name -> {key: value}")
    return {str(name): {str(k): v if isinstance(v, str) else json.dumps(v)
                        for k, v in entries.items()}
            for name, entries in doc.items()}


class RecorderNode(Node):
    def __init__(self, **node_options):
        super().__init__("recorder", **node_options)
        # Read once, at the start: a later `ros2 param set` is refused (read-only) rather than ignored.
        fixed = ParameterDescriptor(read_only=True)
        self.declare_parameter("output", "", fixed)
        self.declare_parameter("topics", list(contract.RECORDED_TOPICS), fixed)
        self.declare_parameter("chunk_size_bytes", DEFAULT_CHUNK_SIZE_BYTES, fixed)
        self.declare_parameter("max_chunk_duration_s", 1.0, fixed)
        self.declare_parameter("metadata_json", "", fixed)
        self.stop_after_run = bool(self.declare_parameter("stop_after_run", True, fixed).value)
        self.run_finished: dict | None = None  # the plant's `finished` event, once recorded
        self._run_finished_at = 0.0
        # ros2 bag record's: each topic subscribed once it has publishers, with the QoS they offer (rosbag2's)
        self.qos_from_publishers = bool(self.declare_parameter("qos_from_publishers", False, fixed).value)
        output = self.get_parameter("output").value
        if not output:
            raise ValueError("parameter 'output' (path of the .mcap file) is required")
        topics: list[str] = list(self.get_parameter("topics").value or [])
        chunk = int(self.get_parameter("chunk_size_bytes").value)
        max_dur = float(self.get_parameter("max_chunk_duration_s").value)
        metadata = parse_metadata_json(self.get_parameter("metadata_json").value)
        if not output.endswith(".mcap"):
            # A directory-like output gets a file inside it (rosbag2 habit).
            os.makedirs(output, exist_ok=True)
            output = os.path.join(output, os.path.basename(os.path.normpath(output)) + "_0.mcap")
        self.output = output
        self.max_chunk_duration_s = max_dur
        # Chunks compress on a worker thread: the node's own thread keeps receiving (and, composed, stepping).
        self.writer = Ros2McapWriter(output, chunk_size_bytes=chunk,
                                     max_chunk_duration_ns=int(max_dur * 1e9), background=True)
        for name, data in metadata.items():
            self.writer.add_metadata(name, data)
        self.writer.add_metadata("quartercar_recorder", {
            "topics": json.dumps(topics), "output": output,
            "started_unix_s": f"{time.time():.6f}", "node": self.get_fully_qualified_name()})
        self._pending = [t for t in topics]
        self._channels: dict[str, int] = {}
        self._gaps: dict[str, SequenceGaps] = {}  # per topic received through DDS
        self._subs = []
        self._waiter = None  # a ReaderWait of the drained subscriptions, rebuilt when they change
        self._open_since: float | None = None
        clock = self.get_clock()
        self._sim_time_ns = 0
        # Log time of a message: its reception time, or on sim time the newest /clock (lockstep).
        self.log_time_ns = lambda: clock.now().nanoseconds
        self._log_reception = True
        self.status_pub = self.create_publisher(String, STATUS_TOPIC, STATUS_QOS)
        self.progress_pub = None  # on sim time, once /clock is recorded (poll_graph)
        self._recorded_through_ns = -1  # sim time before which every queued message has been taken
        self._progress_sent_ns = -1
        self.metadata_records = 0
        self.endpoints = RunEndpoints(self.get_logger().warning)
        # Every subscription of a recorder in its own process is drained by it (drain), never by the executor.
        self._drained = SelfTakenGroup(taken=True)
        if intra_process.active():  # composed: the orchestrator calls add_metadata; the executor takes the events
            self.create_subscription(String, METADATA_TOPIC, self._on_metadata, contract.latched_qos())
            self.create_subscription(ParameterEvent, PARAMETER_EVENTS, self._record_parameter_event,
                                     qos_profile_parameter_events)
        else:
            metadata = self.create_subscription(String, METADATA_TOPIC, lambda _data: None, contract.latched_qos(),
                                                raw=True, callback_group=self._drained)
            self._subs.append((metadata, lambda data, _info: self._on_metadata(deserialize_message(data, String))))
            changes = self.create_subscription(ParameterEvent, PARAMETER_EVENTS, lambda _data: None,
                                               qos_profile_parameter_events, raw=True, callback_group=self._drained)
            self._subs.append((changes, self._on_parameter_event))
        self._changes_channel: int | None = None
        self.poll_graph()

    def _on_metadata(self, msg: String) -> None:
        try:
            records = parse_metadata_json(msg.data)
        except ValueError as exc:
            self.get_logger().error(f"ignored {METADATA_TOPIC}: {exc}")
            return
        self.add_metadata(records)

    def _on_parameter_event(self, data: bytes, _info) -> None:
        self._record_parameter_event(deserialize_message(data, ParameterEvent))

    def _record_parameter_event(self, event: ParameterEvent) -> None:
        """Record each live change of a parameter (not the declarations at start-up) in PARAMETER_CHANGES."""
        if not event.changed_parameters:
            return
        if self._changes_channel is None:
            self._changes_channel = self.writer.add_topic(PARAMETER_CHANGES, "std_msgs/msg/String",
                                                          qos_profiles_yaml())
        now = self.log_time_ns()
        for parameter in event.changed_parameters:
            line = json.dumps({"event": "parameter_changed", "node": event.node, "name": parameter.name,
                               "value": parameter_value_to_python(parameter.value),
                               "stamp_s": contract.stamp_to_ns(event.stamp) * 1e-9})
            self.writer.write(self._changes_channel, now, now, serialize_message(String(data=line)))

    def add_metadata(self, records: dict[str, dict[str, str]]) -> None:
        """Metadata records for the file (what /recorder/metadata carries; a composed run calls it directly)."""
        for name, data in records.items():
            self.writer.add_metadata(name, data)
        self.metadata_records += len(records)

    # -- subscriptions ------------------------------------------------------
    def _offered_qos_yaml(self, topic: str) -> str:
        """YAML of the publishers' offered QoS (rosbag2 records those)."""
        try:
            infos = self.get_publishers_info_by_topic(topic)
        except Exception:
            infos = []
        if not infos:
            return qos_profiles_yaml("reliable", "volatile", "keep_last", contract.LOOP_DEPTH)
        parts = []
        for info in infos:
            q = info.qos_profile
            try:
                parts.append(qos_profiles_yaml(_policy_name(q.reliability),
                                               _policy_name(q.durability),
                                               _policy_name(q.history), int(q.depth)))
            except WriterError:
                parts.append(qos_profiles_yaml())
        return "\n".join(parts)

    def _subscription_qos(self, topic: str) -> QoSProfile | None:
        """RECORD_QOS; with qos_from_publishers, rosbag2's request adapted to the publishers' offers (a latched
        topic's history is recorded), None while the topic has no publisher."""
        if not self.qos_from_publishers:
            return RECORD_QOS
        try:
            infos = self.get_publishers_info_by_topic(topic)
        except Exception:
            infos = []
        if not infos:
            return None
        reliability, durability, warning = adapted_request(
            (_policy_name(info.qos_profile.reliability), _policy_name(info.qos_profile.durability)) for info in infos)
        if warning:
            self.get_logger().warning(f"{topic}: {warning}")
        return QoSProfile(reliability=ReliabilityPolicy[reliability.upper()],
                          durability=DurabilityPolicy[durability.upper()],
                          history=HistoryPolicy.KEEP_LAST, depth=contract.LOOP_DEPTH)

    def poll_graph(self) -> None:
        if not self._pending:
            return
        graph = dict(self.get_topic_names_and_types())
        still = []
        for topic in self._pending:
            type_name = CONTRACT_TOPICS.get(topic)
            if type_name is None and graph.get(topic):
                type_name = graph[topic][0]
            qos = self._subscription_qos(topic) if type_name is not None else None
            if qos is None:
                still.append(topic)
                continue
            try:
                msg_class = _message_class(type_name)
                channel = self.writer.add_topic(topic, type_name, self._offered_qos_yaml(topic))
            except Exception as exc:
                self.get_logger().error(f"cannot record {topic} ({type_name}): {exc}")
                continue
            self._channels[topic] = channel
            if intra_process.active():
                # Composed run: loop messages arrive as CDR bytes by direct call (the publisher's packer);
                # the rest through the executor, deserialized (rclpy's EventsExecutor fails on raw
                # subscriptions) and serialized again here.
                if topic in contract.LOOP_TOPICS:
                    sub = intra_process.create_subscription(self, msg_class, topic, self._make_cdr_callback(channel),
                                                            RECORD_QOS, raw=True)
                else:
                    sub = self.create_subscription(msg_class, topic, self._make_object_callback(channel),
                                                   RECORD_QOS)
                self._subs.append((sub, None))  # None: nothing to drain
                continue
            gaps = self._gaps[topic] = SequenceGaps()
            callback = self._make_callback(channel, gaps)
            set_sim_time = drive_sim_clock(self, NODE_CLOCK_UPDATE_NS) if topic == contract.CLOCK else None
            if set_sim_time is not None:
                # On sim time the recorded /clock is also our time source: one reader, not two.
                callback = self._make_clock_callback(channel, set_sim_time, gaps)
                self.log_time_ns = lambda: self._sim_time_ns
                self._log_reception = False
                # Only a recorder on the loop's clock can say how far it has got: a lockstep plant waits on it.
                self.progress_pub = self.create_publisher(TimeReference, contract.RECORDER_PROGRESS,
                                                          contract.progress_qos())
            if topic == contract.PLANT_EVENTS and self.stop_after_run:
                callback = self._watch_run_end(callback)
            sub = self.create_subscription(msg_class, topic, callback, qos, raw=True, callback_group=self._drained)
            # /clock first in every drain, so what is drained with it is logged at the newest sim time.
            self._subs.insert(0 if topic == contract.CLOCK else len(self._subs), (sub, callback))
        self._pending = still
        self._waiter = None

    def drain(self, max_per_topic: int = 2000) -> int:
        """Take every queued sample of every subscription right now.

        Why: the stock executor runs one callback per wait-set round trip
        (~6k msg/s here); taking directly from the subscription handles
        until empty reaches ~55k msg/s.  (rclpy's EventsExecutor would be the
        other option, but it hangs with subscriptions in this environment.)
        """
        taken = 0
        clock_before = self._sim_time_ns
        emptied = True
        for sub, callback in self._subs:
            if callback is None:
                continue  # in-process: written on delivery
            count = 0
            topic = sub.topic_name
            for got in take_queued(sub, max_per_topic, origin=True):
                count += 1
                if not self.endpoints.closed and topic in RUN_START_TOPICS:
                    self._close_endpoints()
                if not self.endpoints.accepts(topic, got[1]["publisher_gid"]):
                    continue
                try:
                    callback(*got)
                except WriterError as exc:  # one unrecordable message must not end the recording
                    self.get_logger().error(f"{sub.topic_name}: message not recorded: {exc}",
                                            throttle_duration_sec=5.0)
            taken += count
            emptied = emptied and count < max_per_topic  # at the limit, more may be waiting
        if emptied:
            # Every queue was emptied after the clock `clock_before` had been taken: a lockstep plant sends
            # step k's clock only once the answers of step k-1 are in, so the messages of earlier steps had
            # been published (a plain twin sent after its stamped answer at most a step later), and are recorded.
            self._recorded_through_ns = clock_before
        return taken

    def _close_endpoints(self) -> None:
        """The plant's first message of the run: the publishers matched now are the run's (run_endpoints.py)."""
        self.endpoints.close(graph_publishers(self, [sub.topic_name for sub, callback in self._subs
                                                     if callback is not None]))

    def wait_for_messages(self, seconds: float) -> None:
        """Sleep until a subscription has a message, or seconds have passed."""
        if self._waiter is None:
            self._waiter = ReaderWait([sub for sub, callback in self._subs if callback is not None], self.context)
        self._waiter.wait(seconds)

    def drain_until_quiet(self, quiet_s: float = 0.05, limit_s: float = 2.0) -> None:
        """Drain until nothing has arrived for quiet_s (at most limit_s): the last samples of a run may
        still be on their way when the orchestrator stops the recorder."""
        deadline = time.monotonic() + limit_s
        last = time.monotonic()
        while time.monotonic() < deadline and time.monotonic() - last < quiet_s:
            if self.drain():
                last = time.monotonic()
            else:
                time.sleep(0.005)

    def _make_object_callback(self, channel: int):
        on_cdr = self._make_cdr_callback(channel)
        return lambda msg: on_cdr(serialize_message(msg))

    def _make_cdr_callback(self, channel: int):
        write = self.writer.write

        def on_cdr(data: bytes) -> None:
            now = self.log_time_ns()
            write(channel, now, now, data)
        return on_cdr

    def _make_clock_callback(self, channel: int, set_sim_time, gaps: SequenceGaps):
        write, count = self.writer.write, gaps.add

        def on_clock(data: bytes, info) -> None:
            count(_sequence_number(info))
            now = read_clock(data)
            if now < 0:  # no sim time (int32 sec allows it): recorded at the last time we had, not a crash
                self.get_logger().warning(f"/clock at a negative time ({now} ns): recorded at the previous "
                                          f"sim time", throttle_duration_sec=5.0)
                write(channel, self._sim_time_ns, _publish_time_ns(info) or self._sim_time_ns, data)
                return
            self._sim_time_ns = now
            write(channel, now, _publish_time_ns(info) or now, data)
            set_sim_time(now)  # the node's own clock (its log lines), every NODE_CLOCK_UPDATE_NS
        return on_clock

    def _make_callback(self, channel: int, gaps: SequenceGaps):
        write, count = self.writer.write, gaps.add

        def on_message(data: bytes, info) -> None:
            count(_sequence_number(info))
            now = (_received_time_ns(info) if self._log_reception else 0) or self.log_time_ns()
            write(channel, now, _publish_time_ns(info) or now, data)
        return on_message

    def _watch_run_end(self, record):
        """The /plant/events callback `record`, noting the plant's `finished` event (stop_after_run)."""
        def on_event(data: bytes, info) -> None:
            record(data, info)
            try:
                event = json.loads(deserialize_message(data, String).data)
            except Exception:  # not JSON: recorded, and ends nothing
                return
            # A `finished` latched by a plant whose run this recorder did not see ends nothing either.
            if (isinstance(event, dict) and event.get("event") == contract.FINISHED and self.run_finished is None
                    and self.writer.message_counts.get(contract.PLANT_JOINT_STATES, 0)):
                self.run_finished, self._run_finished_at = event, time.monotonic()
        return on_event

    def run_recorded(self) -> bool:
        """The plant's run finished and its per-step messages are in (every step's, or after RUN_END_WAIT_S what
        came: a realtime run may have lost some)."""
        if self.run_finished is None:
            return False
        steps = self.run_finished.get("steps")
        counts = self.writer.message_counts
        complete = isinstance(steps, int) and all(counts.get(t, 0) >= steps for t in RUN_END_TOPICS
                                                  if t in self._channels)
        return complete or time.monotonic() - self._run_finished_at >= RUN_END_WAIT_S

    # -- housekeeping ------------------------------------------------------------
    def status(self) -> dict:
        return {contract.STATUS_OUTPUT: self.output, contract.STATUS_MESSAGE_COUNTS: self.writer.message_counts,
                contract.STATUS_LOST_MESSAGES: {topic: gaps.count() for topic, gaps in self._gaps.items()},
                contract.STATUS_BYTES: self.writer.bytes_written + self.writer.open_chunk_bytes,
                contract.STATUS_PENDING_TOPICS: list(self._pending),
                contract.STATUS_PUBLISHER_COUNTS: {sub.topic_name: sub.get_publisher_count() for sub, _ in self._subs},
                contract.STATUS_METADATA_RECORDS: self.metadata_records,
                contract.STATUS_FOREIGN_MESSAGES: dict(self.endpoints.foreign)}

    def publish_status(self) -> None:
        self.status_pub.publish(String(data=json.dumps(self.status())))

    def publish_progress(self) -> None:
        """On sim time: the time before which every message is recorded, if it moved (time_ref; source: our file)."""
        if self.progress_pub is None or self._recorded_through_ns == self._progress_sent_ns:
            return
        msg = TimeReference(source=self.output)
        msg.header.stamp = self.get_clock().now().to_msg()
        contract.set_stamp(msg.time_ref, max(0, self._recorded_through_ns))
        self.progress_pub.publish(msg)
        self._progress_sent_ns = self._recorded_through_ns

    def flush_if_stale(self) -> None:
        """Wall-time bound too: a chunk is never open much longer than
        ``max_chunk_duration_s`` even if sim time runs slowly."""
        if self.writer.open_chunk_bytes:
            if self._open_since is None:
                self._open_since = time.monotonic()
            elif time.monotonic() - self._open_since >= self.max_chunk_duration_s:
                self.writer.flush_chunk()
                self._open_since = None
        else:
            self._open_since = None

    def finish(self) -> str:
        if self._gaps:
            self.writer.add_metadata(COUNTS_RECORD, counts_record(self.writer.message_counts, self._gaps))
        if self.endpoints.foreign:
            self.writer.add_metadata(FOREIGN_RECORD, {t: str(n) for t, n in self.endpoints.foreign.items()})
        self.writer.close()
        counts = self.writer.message_counts
        return (f"recorder: wrote {sum(counts.values())} messages to {self.output}: "
                + ", ".join(f"{t}={n}" for t, n in counts.items()))


def spin_recorder(node: RecorderNode) -> None:
    """Record until SIGINT or SIGTERM (or the plant's run is recorded: stop_after_run), then take what is still
    queued and finalize the file."""
    stop = lambda: shutdown.requested or not rclpy.ok() or node.run_recorded()  # noqa: E731
    try:
        # Wakes us when anything is ready; node.drain() then takes in bulk.
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        next_status = next_poll = next_progress = 0.0
        while not stop():
            # Let messages pile up a little: one drain per 5 ms instead of a wait-set rebuild per
            # message leaves most of the core the recorder would take to the loop (docs/performance.md).
            time.sleep(0.005)
            took = 0
            while (taken := node.drain()):
                took += taken
                if stop() or time.monotonic() >= min(next_status, next_progress):
                    break
            if not took:  # idle: sleep until something arrives
                node.wait_for_messages(0.05)
            now = time.monotonic()
            if now >= next_progress:
                node.publish_progress()
                next_progress = now + PROGRESS_PERIOD_S
            if now >= next_status:
                executor.spin_once(timeout_sec=0.0)  # services, parameters
                next_status = now + STATUS_PERIOD_S
                node.flush_if_stale()
                node.publish_status()
            if now >= next_poll and node._pending:
                next_poll = now + GRAPH_POLL_S
                node.poll_graph()
        # Told to stop: take what is still queued first (samples published just before the signal).
        node.drain_until_quiet()
        if node.run_finished is not None and not shutdown.requested:
            node.get_logger().info(f"the plant's run finished ({node.run_finished.get('steps')} steps): closing "
                                   f"{node.output}")
    except DiskFullError as error:
        node.exit_code = _said_disk_full(error)
    finally:
        if getattr(node, "exit_code", 0) != DISK_FULL_EXIT_CODE:
            try:
                print(node.finish(), flush=True)
            except DiskFullError as error:
                node.exit_code = _said_disk_full(error)
            except Exception as exc:
                print(f"recorder: could not finalize {node.output}: {exc}", file=sys.stderr)
                node.exit_code = 1


def _said_disk_full(error: DiskFullError) -> int:
    """The exit code of a recorder whose disk is full. The file keeps its complete chunks (it reads as
    unfinished); the line said here may well be lost, the log being on the full disk too: the code is what
    tells the runner."""
    try:
        print(f"recorder: error: {error}", file=sys.stderr, flush=True)
    except OSError:
        pass
    return DISK_FULL_EXIT_CODE


def _recorder(**node_options) -> RecorderNode:
    try:
        return RecorderNode(**node_options)
    except DiskFullError as error:   # no room for the file's first records
        raise SystemExit(_said_disk_full(error)) from None


def main(args=None) -> int:
    # Params files checked, one-line errors (exit 2), SIGINT and SIGTERM set shutdown.requested: run_node's.
    return run_node(_recorder, args, spin=spin_recorder)


if __name__ == "__main__":
    sys.exit(main())
