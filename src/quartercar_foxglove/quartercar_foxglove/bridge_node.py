"""``foxglove_bridge`` node: the running loop live in Foxglove, through the foxglove-sdk WebSocket server.

What foxglove_bridge (the ROS package) serves, for this project's nodes, in Python:

* every topic of the graph as a channel (bridge_core: ros2msg schema, cdr encoding), advertised as it
  appears (graph polled every GRAPH_POLL_S) and unadvertised when its last publisher goes;
* a ROS subscription only while a client subscribes to the channel: raw (the CDR bytes as they came off the
  wire, forwarded unchanged), BEST_EFFORT/VOLATILE/KEEP_LAST ``depth`` for streams, so a RELIABLE writer of
  the loop never waits for the bridge's acknowledgements nor resends to it; RELIABLE/TRANSIENT_LOCAL where
  every publisher is latched (/robot_description, /plant/events), replayed to clients that come later;
* with ``use_sim_time`` (lockstep), the Time capability: /clock as the server's time, and the messages' log
  times on it; /clock is read only while some client subscribes to something (each reader costs the plant's
  every step);
* the Parameters capability: get, set and subscribe, relayed to every node's parameter services, names
  ``/node.parameter``; read-only unless ``read_only`` is false (a set is answered with the values the nodes
  keep, and a warning status);
* only to local tools and the browser origins in ``allowed_origins`` (origin_gate: the SDK checks no Origin);
* ``/tf`` (foxglove.FrameTransforms, protobuf), what robot_state_publisher would publish: the URDF from
  /robot_description (parsed when it arrives or changes) and the newest /plant/joint_states and /plant/road
  samples made into each joint's transform (urdf_tf.UrdfTree), at most TF_RATE_HZ times a wall second, the
  fixed joints once per new client and URDF; its readers exist only while a client subscribes to /tf. A graph
  with a ROS /tf of its own (robot_state_publisher running) is served that one instead.

The WebSocket server calls back on its own thread; every ROS call runs on the executor's thread (tasks
handed over with Executor.create_task), and a parameter request waits there for at most
``parameter_timeout`` per request.

    ros2 run quartercar_foxglove bridge_node --ros-args -p port:=8765 -p use_sim_time:=true
"""
from __future__ import annotations

import collections
import sys
import threading
import time

import foxglove
import rclpy
from foxglove import Channel, Schema
from foxglove.channels import FrameTransformsChannel
from foxglove.messages import FrameTransform, FrameTransforms, Quaternion, Timestamp, Vector3
from foxglove.websocket import Capability, StatusLevel
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterEvent, ParameterValue
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_parameter_events
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from quartercar_common import contract
from quartercar_common.cdr import read_clock, read_joint_state
from quartercar_common.node_support import StartupError, drive_sim_clock, run_node, shutdown
from quartercar_common.polling import take_queued
from quartercar_recording.player_node import message_class

from . import bridge_core as core
from . import origin_gate, urdf_tf

GRAPH_POLL_S = 1.0       # new topics are advertised within this
BATCH_S = 0.01           # while samples flow: one drain of every subscription per 10 ms
IDLE_WAIT_S = 0.05       # nothing subscribed: the executor waits this long (a signal is seen within it)
TIME_PERIOD_S = 0.01     # the Time capability: at most 100 time updates a second (a lockstep /clock runs faster)
NODE_CLOCK_UPDATE_NS = 10_000_000
DRAIN_LIMIT = 1000       # per subscription and drain: samples beyond it wait for the next one
LATCHED_DEPTH = contract.latched_qos().depth  # what a latched topic's late subscriber gets (its replay cache)
TF_RATE_HZ = 60.0        # /tf: at most this many messages a wall second (the plant steps at up to 1 kHz)
TF_JOINT_TOPICS = (contract.PLANT_JOINT_STATES, contract.PLANT_ROAD)  # the joint positions /tf is made of
TF_INPUTS = (*TF_JOINT_TOPICS, contract.ROBOT_DESCRIPTION)

# foxglove.ParameterType for bridge_core's hints (the SDK derives the rest from the value)
_HINTS = {core.HINT_FLOAT64: foxglove.ParameterType.Float64,
          core.HINT_FLOAT64_ARRAY: foxglove.ParameterType.Float64Array,
          core.HINT_BYTE_ARRAY: foxglove.ParameterType.ByteArray}
# rcl_interfaces/ParameterValue's field for each type
_VALUE_FIELDS = {core.BOOL: "bool_value", core.INTEGER: "integer_value", core.DOUBLE: "double_value",
                 core.STRING: "string_value", core.BYTE_ARRAY: "byte_array_value",
                 core.BOOL_ARRAY: "bool_array_value", core.INTEGER_ARRAY: "integer_array_value",
                 core.DOUBLE_ARRAY: "double_array_value", core.STRING_ARRAY: "string_array_value"}


def stream_qos(depth: int) -> QoSProfile:
    """A subscription that never holds a writer back: best effort, volatile, the newest `depth` samples."""
    return QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE,
                      history=HistoryPolicy.KEEP_LAST, depth=depth)


def hint_of(parameter_type) -> str | None:
    """bridge_core's hint of a foxglove.ParameterType (not hashable, hence no dict)."""
    return next((hint for hint, t in _HINTS.items() if t == parameter_type), None)


def ros_value(ros_type: int, value) -> ParameterValue:
    msg = ParameterValue(type=ros_type)
    if ros_type in _VALUE_FIELDS:
        if ros_type == core.BYTE_ARRAY:
            value = [bytes([b]) for b in value]
        setattr(msg, _VALUE_FIELDS[ros_type], value)
    return msg


def frame_transform(stamp_ns: int, transform: urdf_tf.Transform) -> FrameTransform:
    sec, nsec = divmod(stamp_ns, 1_000_000_000)
    (x, y, z), (qx, qy, qz, qw) = transform.translation, transform.rotation
    return FrameTransform(timestamp=Timestamp(sec, nsec), parent_frame_id=transform.parent,
                          child_frame_id=transform.child, translation=Vector3(x=x, y=y, z=z),
                          rotation=Quaternion(x=qx, y=qy, z=qz, w=qw))


def foxglove_parameter(name: str, ros_type: int, value) -> foxglove.Parameter:
    value, hint = core.to_foxglove(ros_type, value)
    return foxglove.Parameter(name, value=value, type=_HINTS.get(hint))


class _Topic:
    """One advertised channel and, while clients subscribe to it, its ROS subscription."""

    def __init__(self, spec: core.ChannelSpec, channel: Channel, msg_type):
        self.spec, self.channel, self.msg_type = spec, channel, msg_type
        self.clients: set[int] = set()
        self.subscription = None
        self.forward = None  # the subscription's callback: log to the channel
        self.cache: collections.deque | None = None  # a latched topic's last messages, for later clients


class FoxgloveBridge(Node):
    def __init__(self, **node_options):
        super().__init__(core.NODE_NAME, **node_options)
        host = self.declare_parameter("address", core.DEFAULT_HOST).value
        port = self.declare_parameter("port", core.DEFAULT_PORT).value
        self.depth = int(self.declare_parameter("depth", 100).value)
        self.parameter_timeout = float(self.declare_parameter("parameter_timeout", 2.0).value)
        self.include_hidden = bool(self.declare_parameter("include_hidden", False).value)
        self.read_only = bool(self.declare_parameter("read_only", True).value)
        origins = [core.parse_origin_pattern(o) for o in
                   self.declare_parameter("allowed_origins", list(core.DEFAULT_ORIGINS)).value]
        if not 0 <= port <= 65535 or self.depth < 1 or not self.parameter_timeout > 0:
            raise ValueError(f"port must be 0..65535, depth >= 1 and parameter_timeout > 0, got {port}, "
                             f"{self.depth}, {self.parameter_timeout}")
        self.set_sim_time = drive_sim_clock(self, NODE_CLOCK_UPDATE_NS)  # None on wall time
        self.sim_time = self.set_sim_time is not None
        self.sim_ns = 0
        self._next_time_s = 0.0
        self._sent_time_ns = -1
        self._clock_reader = None
        self._topics: dict[str, _Topic] = {}
        self._by_channel: dict[int, _Topic] = {}
        self._definitions: dict[str, str] = {}
        self._skipped: set[str] = set()
        self._param_clients: dict[str, AsyncParameterClient] = {}
        self._watched_parameters: set[str] = set()
        self._parameter_events = None
        self._tf_channel: FrameTransformsChannel | None = None
        self._tf_clients: set[int] = set()
        self._tf_tree: urdf_tf.UrdfTree | None = None
        self._tf_urdf: bytes | None = None        # the CDR of the URDF parsed (or refused) last
        self._tf_samples: dict[str, bytes] = {}   # the newest sample of each of TF_JOINT_TOPICS
        self._tf_fresh = False                    # a sample or URDF not yet sent
        self._tf_fixed_due = False                # the fixed joints: a new client or URDF
        self._next_tf_s = 0.0
        self._relays = 0  # parameter requests under way: the loop then spins the executor more often
        self._relays_lock = threading.Lock()
        self.executor_ = SingleThreadedExecutor()
        self.executor_.add_node(self)
        capabilities = [Capability.Parameters, *([Capability.Time] if self.sim_time else [])]
        self.fg_context = foxglove.Context()
        # The SDK's server on loopback behind TLS that only the gate can speak; clients connect to the gate.
        certificate, key = origin_gate.loopback_credentials()
        self.server = foxglove.start_server(name="quartercar", host=origin_gate.LOOPBACK, port=0,
                                            capabilities=capabilities, server_listener=self,
                                            supported_encodings=[core.MESSAGE_ENCODING], context=self.fg_context,
                                            tls_cert=certificate, tls_key=key)
        try:
            self.gate = origin_gate.OriginGate(host, port, self.server.port, certificate,
                                               allowed=lambda origin: core.origin_allowed(origin, origins),
                                               refused=self._refused_origin)
        except OSError as error:  # the port taken, a host not of this machine
            self.server.stop()
            raise StartupError(f"cannot serve on {host}:{port}: {error.strerror or error}") from None
        self.port = self.gate.port
        self.set_parameters([Parameter("port", value=self.port)])  # the port taken, as foxglove_bridge does
        self.get_logger().info(core.connect_line(host, self.port))
        self.poll_graph()

    # -- channels ------------------------------------------------------------------------------------------
    def poll_graph(self) -> None:
        """Advertise the graph's new topics, unadvertise those without a publisher any more."""
        graph = [(t, types) for t, types in self.get_topic_names_and_types() if self.count_publishers(t)]
        table = core.channel_table(graph, self.include_hidden, self._definitions, self._schema_missing)
        for topic in [t for t in self._topics if t not in table]:
            entry = self._topics.pop(topic)
            self._by_channel.pop(entry.channel.id(), None)
            self._unsubscribe_ros(entry)
            entry.channel.close()
        self._advertise_tf(contract.TF not in table)
        for topic, spec in table.items():
            if topic in self._topics or topic in self._skipped:
                continue
            try:
                msg_type = message_class(spec.schema_name)
            except ValueError as error:
                self._skipped.add(topic)
                self.get_logger().warning(f"not serving {topic}: {error}")
                continue
            channel = Channel(topic, schema=Schema(name=spec.schema_name, encoding=spec.schema_encoding,
                                                   data=spec.schema.encode()),
                              message_encoding=spec.encoding, context=self.fg_context)
            self._topics[topic] = entry = _Topic(spec, channel, msg_type)
            self._by_channel[channel.id()] = entry
            self._update_reader(entry)  # /tf's clients may be waiting for it

    def _schema_missing(self, topic: str, type_name: str, error) -> None:
        if topic not in self._skipped:
            self._skipped.add(topic)
            self.get_logger().warning(f"not serving {topic} ({type_name}): {error}")

    def on_subscribe(self, client, channel) -> None:  # the server's thread
        self.executor_.create_task(self._subscribe, channel.id, client.id)

    def on_unsubscribe(self, client, channel) -> None:
        self.executor_.create_task(self._unsubscribe, channel.id, client.id)

    def _subscribe(self, channel_id: int, client_id: int) -> None:
        if self._tf_channel is not None and channel_id == self._tf_channel.id():
            self._tf_clients.add(client_id)
            self._tf_fixed_due = self._tf_fresh = True  # the new client gets every transform at once
            self._update_tf_readers()
            return
        entry = self._by_channel.get(channel_id)
        if entry is None:
            return
        entry.clients.add(client_id)
        if entry.spec.topic == contract.CLOCK:
            self._update_clock_reader()
        elif entry.subscription is None:
            self._subscribe_ros(entry)
        elif entry.cache:  # a later client of a latched topic: what the first one got (the others again)
            for data, log_time in entry.cache:
                entry.channel.log(data, log_time=log_time)
        self._update_clock_reader()

    def _unsubscribe(self, channel_id: int, client_id: int) -> None:
        if self._tf_channel is not None and channel_id == self._tf_channel.id():
            self._tf_clients.discard(client_id)
            self._update_tf_readers()
            return
        entry = self._by_channel.get(channel_id)
        if entry is None:
            return
        entry.clients.discard(client_id)
        self._update_reader(entry)
        self._update_clock_reader()

    def _wanted(self, entry: _Topic) -> bool:
        """A topic is read while a client subscribes to it, or to /tf if /tf is made of it."""
        return bool(entry.clients) or (bool(self._tf_clients) and entry.spec.topic in TF_INPUTS)

    def _update_reader(self, entry: _Topic) -> None:
        if entry.spec.topic == contract.CLOCK:
            return  # _update_clock_reader's
        if self._wanted(entry) and entry.subscription is None:
            self._subscribe_ros(entry)
        elif not self._wanted(entry):
            self._unsubscribe_ros(entry)

    def _subscribe_ros(self, entry: _Topic) -> None:
        topic = entry.spec.topic
        durabilities = [p.qos_profile.durability.name.lower() for p in self.get_publishers_info_by_topic(topic)]
        latched = core.stream_or_latched(durabilities) == "latched"
        entry.cache = collections.deque(maxlen=LATCHED_DEPTH) if latched else None
        log = entry.channel.log
        tf_input = self._on_description if topic == contract.ROBOT_DESCRIPTION else (
            self._on_joint_sample(topic) if topic in TF_JOINT_TOPICS else None)

        def forward(data: bytes) -> None:
            if tf_input is not None:
                tf_input(data)
            if self.sim_time and self._clock_reader is not None and not self.sim_ns and not latched:
                return  # on sim time before the first /clock: no time to log it at (a latched message is state)
            log_time = self.log_time_ns()
            if entry.clients:
                log(data, log_time=log_time)
            if entry.cache is not None:
                entry.cache.append((data, log_time))
        entry.forward = forward
        qos = contract.latched_qos() if latched else stream_qos(self.depth)
        entry.subscription = self.create_subscription(entry.msg_type, topic, forward, qos, raw=True)

    def _unsubscribe_ros(self, entry: _Topic) -> None:
        if entry.subscription is not None:
            self.destroy_subscription(entry.subscription)
            entry.subscription = None

    # -- time ----------------------------------------------------------------------------------------------
    def log_time_ns(self) -> int:
        return self.sim_ns if self.sim_time else time.time_ns()

    def _update_clock_reader(self) -> None:
        """/clock is read while its channel has clients, or on sim time while any channel has (the Time
        capability): one reader for both."""
        clock = self._topics.get(contract.CLOCK)
        wanted = bool(clock and clock.clients) or (self.sim_time and (
            bool(self._tf_clients) or any(e.clients for e in self._topics.values())))
        if wanted and self._clock_reader is None:
            self._clock_reader = self.create_subscription(Clock, contract.CLOCK, self._on_clock,
                                                          stream_qos(self.depth), raw=True)
        elif not wanted and self._clock_reader is not None:
            self.destroy_subscription(self._clock_reader)
            self._clock_reader = None
            self.sim_ns = 0  # unknown until /clock is read again: nothing is logged at a stale time meanwhile

    def _on_clock(self, data: bytes) -> None:
        try:
            now = read_clock(data)
        except ValueError:
            return
        if self.sim_time and now >= 0:
            self.sim_ns = now
            self.set_sim_time(now)
        clock = self._topics.get(contract.CLOCK)
        if clock is not None and clock.clients:
            clock.channel.log(data, log_time=self.log_time_ns())

    def broadcast_time(self) -> None:
        """The newest sim time to the clients, at most every TIME_PERIOD_S."""
        if not self.sim_time or not self.sim_ns or self.sim_ns == self._sent_time_ns:
            return
        now = time.monotonic()
        if now >= self._next_time_s:
            self._next_time_s = now + TIME_PERIOD_S
            self._sent_time_ns = self.sim_ns
            self.server.broadcast_time(self.sim_ns)

    # -- /tf -----------------------------------------------------------------------------------------------
    def _advertise_tf(self, wanted: bool) -> None:
        """The /tf channel, unless the graph has a /tf of its own (then served as any other topic)."""
        if wanted and self._tf_channel is None:
            self._tf_channel = FrameTransformsChannel(contract.TF, context=self.fg_context)
        elif not wanted and self._tf_channel is not None:
            self._tf_channel.close()
            self._tf_channel = None
            self._tf_clients.clear()
            self._update_tf_readers()

    def _update_tf_readers(self) -> None:
        if not self._tf_clients:
            self._tf_samples.clear()  # stale once the readers go: a later client waits for new samples
        for topic in TF_INPUTS:
            entry = self._topics.get(topic)
            if entry is not None:
                self._update_reader(entry)
        self._update_clock_reader()

    def _on_joint_sample(self, topic: str):
        samples = self._tf_samples

        def keep(data: bytes) -> None:  # per sample: the newest is kept, decoded only when sent
            samples[topic] = data
            self._tf_fresh = True
        return keep

    def _on_description(self, data: bytes) -> None:
        if data == self._tf_urdf:
            return
        self._tf_urdf = data
        try:
            self._tf_tree = urdf_tf.UrdfTree.from_urdf(deserialize_message(data, String).data)
        except ValueError as error:
            self._tf_tree = None
            self.get_logger().warning(f"no {contract.TF} from {contract.ROBOT_DESCRIPTION}: {error}")
        self._tf_fixed_due = self._tf_fresh = True

    def publish_tf(self) -> None:
        """The transforms of the newest joint positions (and the fixed joints when due) to /tf's clients, at most
        TF_RATE_HZ times a second."""
        channel, tree = self._tf_channel, self._tf_tree
        if channel is None or tree is None or not self._tf_clients or not (self._tf_fresh or self._tf_fixed_due):
            return
        now = time.monotonic()
        if now < self._next_tf_s or (self.sim_time and not self.sim_ns):
            return  # too soon, or on sim time before the first /clock
        log_time = self.log_time_ns()
        stamped = [(log_time, t) for t in tree.fixed_transforms()] if self._tf_fixed_due else []
        samples = []
        for topic in TF_JOINT_TOPICS:
            if topic in self._tf_samples:
                try:
                    samples.append(read_joint_state(self._tf_samples[topic]))
                except ValueError:
                    pass  # not little-endian CDR (a foreign writer): its joints are not drawn
        stamped += urdf_tf.stamped_transforms(tree, samples)
        self._tf_fresh = self._tf_fixed_due = False
        if stamped:
            self._next_tf_s = now + 1.0 / TF_RATE_HZ
            channel.log(FrameTransforms(transforms=[frame_transform(*item) for item in stamped]), log_time=log_time)

    # -- the loop --------------------------------------------------------------------------------------------
    def drain(self) -> int:
        """Take every queued sample of every subscription (the executor takes one per wait-set round trip)."""
        taken = 0
        readers = [(self._clock_reader, self._on_clock)] if self._clock_reader is not None else []
        readers += [(e.subscription, e.forward) for e in self._topics.values() if e.subscription is not None]
        for subscription, callback in readers:
            for data, _ in take_queued(subscription, DRAIN_LIMIT):
                callback(data)
                taken += 1
        return taken

    def busy(self) -> bool:
        return self._clock_reader is not None or any(e.subscription is not None for e in self._topics.values())

    def spin(self) -> None:
        next_poll = time.monotonic() + GRAPH_POLL_S
        while not shutdown.requested and rclpy.ok():
            with self._relays_lock:
                rounds = 20 if self._relays else 1
            for i in range(rounds):
                self.executor_.spin_once(timeout_sec=0.0 if i or self.busy() else IDLE_WAIT_S)
            self.drain()
            self.broadcast_time()
            self.publish_tf()
            if time.monotonic() >= next_poll:
                next_poll = time.monotonic() + GRAPH_POLL_S
                self.poll_graph()
            if self.busy():
                time.sleep(BATCH_S)  # let samples pile up: a drain per batch, not a wake-up per sample

    def close(self) -> None:
        self.gate.close()
        self.server.stop()

    def _refused_origin(self, origin: str) -> None:  # the gate's thread
        self.get_logger().warning(f"refused a client from origin {origin}; to allow it: --foxglove-origin {origin} "
                                  f"(or -p allowed_origins:=\"[..., '{origin}']\")")

    # -- parameters ------------------------------------------------------------------------------------------
    def on_get_parameters(self, client, param_names, request_id=None):  # the server's thread
        return self._relay(self._plan_get, list(param_names))

    def on_set_parameters(self, client, parameters, request_id=None):
        if self.read_only:  # the values the nodes keep, and why
            names = [p.name for p in parameters]
            self.get_logger().warning(f"refused to set {', '.join(names)}: the bridge is read-only (quartercar "
                                      "simulate --foxglove-params, or -p read_only:=false, allows changes)")
            self.server.publish_status("This bridge is read-only: parameters cannot be changed from Foxglove "
                                       "(start the run with --foxglove-params to allow it).", StatusLevel.Warning,
                                       id="read-only")
            return self._relay(self._plan_get, names) if names else []
        items = [(p.name, p.get_value(), hint_of(p.type)) for p in parameters]
        return self._relay(self._plan_set, items)

    def on_parameters_subscribe(self, param_names) -> None:
        self.executor_.create_task(self._watch, list(param_names), True)

    def on_parameters_unsubscribe(self, param_names) -> None:
        self.executor_.create_task(self._watch, list(param_names), False)

    def _relay(self, plan, argument) -> list[foxglove.Parameter]:
        """Run plan(argument) on the executor's thread: it returns one task per node; wait for them until the
        timeout and return what the nodes that answered said."""
        deadline = time.monotonic() + self.parameter_timeout
        with self._relays_lock:
            self._relays += 1
        try:
            planned = self.executor_.create_task(plan, argument)
            tasks = self._wait([planned], deadline)[0] or []
            answers = self._wait(tasks, deadline)
        finally:
            with self._relays_lock:
                self._relays -= 1
        out = []
        for task, answer in zip(tasks, answers):
            if answer is None:
                task.cancel()  # a node that did not answer in time: drop its request
                continue
            out += [foxglove_parameter(name, ros_type, value) for name, ros_type, value in answer
                    if ros_type != core.NOT_SET]
        return out

    @staticmethod
    def _wait(tasks, deadline: float) -> list:
        while time.monotonic() < deadline and not all(t.done() for t in tasks):
            time.sleep(0.002)
        results = []
        for task in tasks:
            try:
                results.append(task.result() if task.done() else None)
            except Exception:
                results.append(None)
        return results

    def _client(self, node: str) -> AsyncParameterClient:
        if node not in self._param_clients:
            self._param_clients[node] = AsyncParameterClient(self, node)
        return self._param_clients[node]

    def _parameter_nodes(self) -> list[str]:
        """Every other node that serves its parameters (list and get)."""
        own = self.get_fully_qualified_name()
        nodes = []
        for name, namespace in self.get_node_names_and_namespaces():
            fqn = core.node_fqn(namespace, name)
            if fqn == own:
                continue
            services = {t for _, types in self.get_service_names_and_types_by_node(name, namespace) for t in types}
            if {"rcl_interfaces/srv/ListParameters", "rcl_interfaces/srv/GetParameters"} <= services:
                nodes.append(fqn)
        return sorted(set(nodes))

    def _plan_get(self, names: list[str]) -> list:
        grouped = core.group_by_node(names) if names else {node: [] for node in self._parameter_nodes()}
        own = self.get_fully_qualified_name()
        return [self.executor_.create_task(self._get_node, node, params)
                for node, params in grouped.items() if node != own]

    async def _get_node(self, node: str, params: list[str]) -> list[tuple[str, int, object]]:
        client = self._client(node)
        if not client.services_are_ready():
            return []
        if not params:
            listed = await client.list_parameters()
            params = sorted(listed.result.names)
        got = await client.get_parameters(params)
        return [(core.full_name(node, p), v.type, parameter_value_to_python(v)) for p, v in zip(params, got.values)]

    def _plan_set(self, items: list[tuple[str, object, str | None]]) -> list:
        grouped: dict[str, list] = {}
        for name, value, hint in items:
            try:
                node, param = core.split_name(name)
            except ValueError as error:
                self.get_logger().warning(f"set parameters: {error}")
                continue
            grouped.setdefault(node, []).append((param, value, hint))
        return [self.executor_.create_task(self._set_node, node, params) for node, params in grouped.items()]

    async def _set_node(self, node: str, items: list) -> list[tuple[str, int, object]]:
        """Set on one node, each value in the parameter's current type where the client's is ambiguous;
        answer with the values read back (a refused value shows as the one the node kept)."""
        client = self._client(node)
        if not client.services_are_ready():
            return []
        names = [param for param, _, _ in items]
        current = await client.get_parameters(names)
        msgs = []
        for (param, value, hint), now in zip(items, current.values):
            try:
                ros_type, converted = core.to_ros(value, hint, now.type)
            except ValueError as error:
                self.get_logger().warning(f"set {core.full_name(node, param)}: {error}")
                continue
            msgs.append(ParameterMsg(name=param, value=ros_value(ros_type, converted)))
        if msgs:
            done = await client.set_parameters(msgs)
            for msg, result in zip(msgs, done.results):
                if not result.successful:
                    self.get_logger().warning(f"{core.full_name(node, msg.name)} not set: {result.reason}")
        after = await client.get_parameters(names)
        return [(core.full_name(node, p), v.type, parameter_value_to_python(v)) for p, v in zip(names, after.values)]

    def _watch(self, names: list[str], add: bool) -> None:
        """Parameter updates for the names clients subscribed to, from /parameter_events."""
        if add:
            self._watched_parameters.update(names)
        else:
            self._watched_parameters.difference_update(names)
        if self._watched_parameters and self._parameter_events is None:
            self._parameter_events = self.create_subscription(ParameterEvent, "/parameter_events",
                                                              self._on_parameter_event, qos_profile_parameter_events)
        elif not self._watched_parameters and self._parameter_events is not None:
            self.destroy_subscription(self._parameter_events)
            self._parameter_events = None

    def _on_parameter_event(self, event: ParameterEvent) -> None:
        changed = [foxglove_parameter(name, p.value.type, parameter_value_to_python(p.value))
                   for p in [*event.new_parameters, *event.changed_parameters]
                   if (name := core.full_name(event.node, p.name)) in self._watched_parameters]
        if changed:
            self.server.publish_parameter_values(changed)


def spin_bridge(node: FoxgloveBridge) -> None:
    try:
        node.spin()
    finally:
        node.close()


def main(args=None) -> int:
    return run_node(FoxgloveBridge, args, spin=spin_bridge)


if __name__ == "__main__":
    sys.exit(main())
