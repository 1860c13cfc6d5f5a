"""``player`` node: replay a recording's serialized messages with their recorded timing.

Thin rclpy shell around :mod:`quartercar_recording.player` (like ``ros2 bag play``):
one publisher per played topic, of the recorded type, that publishes the
recorded CDR bytes unchanged; message *i* goes out at
``start + (t_i - t_0) / rate`` of wall time.

    ros2 run quartercar_recording player_node --ros-args -p recording:=/data/run1.mcap \
        -p rate:=2.0 -p "topics:=['/plant/joint_states']" -p "remap:=['/plant/imu:=/imu']"
"""
from __future__ import annotations

import importlib
import sys
import threading
import time

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from quartercar_common import contract
from quartercar_common.node_support import REALTIME_TIMER_SLACK_NS, run_node, set_timer_slack, shutdown
from quartercar_common.yaml_file import YamlFileError, load_yaml_text

from .player import (
    QOS_DURATIONS,
    Schedule,
    absolute_topic,
    adapted_offer,
    load_qos_overrides,
    open_bag,
    parse_remaps,
    playback_window,
    select_topics,
)

NAME = "player"
BUSY_WAIT_NS = 50_000           # the last 50 us before a message is due: spin, don't sleep (1 us timer slack)
MAX_SLEEP_S = 0.05              # sleep in slices: a signal is seen within 50 ms
ACK_TIMEOUT_S = 5.0             # at the end: at most this long for reliable subscribers to ack (loaded: slow)
MATCH_SETTLE_S = 0.25           # with --wait-for-subscribers: after the matches, before the first message


def message_class(type_name: str):
    """'pkg/msg/Name' -> the generated class; ValueError if it is not installed."""
    parts = type_name.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        raise ValueError(f"unsupported type name {type_name!r}")
    try:
        return getattr(importlib.import_module(f"{parts[0]}.{parts[1]}"), parts[2])
    except (ImportError, AttributeError):
        raise ValueError(f"message type {type_name} is not installed") from None


def qos_profile(policies: dict, depth: int = contract.LOOP_DEPTH) -> QoSProfile:
    """An rclpy QoSProfile from player.qos_policies' dict; KEEP_LAST *depth* unless it sets the history."""
    kwargs: dict = {"history": HistoryPolicy.KEEP_LAST, "depth": depth}
    for key, value in policies.items():
        if value is None:
            continue
        if key in QOS_DURATIONS:
            kwargs[key] = Duration(nanoseconds=value)
        elif key == "history":
            kwargs[key] = HistoryPolicy.get_from_short_key(value)
        elif key == "reliability":
            kwargs[key] = ReliabilityPolicy.get_from_short_key(value)
        elif key == "durability":
            kwargs[key] = DurabilityPolicy.get_from_short_key(value)
        elif key == "liveliness":
            kwargs[key] = LivelinessPolicy.get_from_short_key(value)
        else:
            kwargs[key] = value
    return QoSProfile(**kwargs)


def _say_warning(text: str) -> None:
    print(f"{NAME}: warning: {text}", file=sys.stderr, flush=True)


def _number(value, name: str, low: float, what: str, integer: bool = False):
    if isinstance(value, bool) or not isinstance(value, int if integer else (int, float)) or not value >= low:
        raise ValueError(f"parameter '{name}' must be {what}, got {value!r}")
    return value


class PlayerNode(Node):
    def __init__(self):
        super().__init__(NAME)
        dynamic = ParameterDescriptor(dynamic_typing=True)
        recording = self.declare_parameter("recording", "").value
        rate = self.declare_parameter("rate", 1.0, dynamic).value
        self.loop = bool(self.declare_parameter("loop", False).value)
        topics = self.declare_parameter("topics", Parameter.Type.STRING_ARRAY).value or []
        remap = self.declare_parameter("remap", Parameter.Type.STRING_ARRAY).value or []
        clock_hz = self.declare_parameter("clock_frequency", 0.0, dynamic).value
        self.clock_topics_all = bool(self.declare_parameter("clock_topics_all", False).value)
        clock_topics = self.declare_parameter("clock_topics", Parameter.Type.STRING_ARRAY).value or []
        replay_clock = bool(self.declare_parameter("replay_clock", False).value)
        wait = self.declare_parameter("wait_for_subscribers", 0, dynamic).value
        delay = self.declare_parameter("delay", 0.0, dynamic).value
        start_offset = self.declare_parameter("start_offset", 0.0, dynamic).value
        duration = self.declare_parameter("playback_duration", -1.0, dynamic).value
        until_ns = self.declare_parameter("playback_until_ns", -1, dynamic).value
        overrides_path = self.declare_parameter("qos_profile_overrides_path", "").value
        self.pause_requested = bool(self.declare_parameter("paused", False).value)
        if not recording:
            raise ValueError("parameter 'recording' (path of the .mcap file) is required")
        if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not rate > 0:
            raise ValueError(f"parameter 'rate' must be a number > 0, got {rate!r}")
        _number(clock_hz, "clock_frequency", 0, "a number >= 0")
        _number(wait, "wait_for_subscribers", 0, "an integer >= 0", integer=True)
        _number(delay, "delay", 0, "a number of seconds >= 0")
        _number(start_offset, "start_offset", 0, "a number of seconds >= 0")
        _number(duration, "playback_duration", -float("inf"), "a number of seconds (< 0: to the end)")
        _number(until_ns, "playback_until_ns", -2**63, "an integer of ns (< 0: to the end)", integer=True)
        self.delay_s = float(delay)
        self.rate = float(rate)
        self.clock_period_ns = int(1e9 / clock_hz) if clock_hz else 0
        self.clock_topics = {absolute_topic(t) for t in clock_topics}
        self.wait_for_subscribers = wait
        remaps = parse_remaps(remap)
        overrides = self._load_overrides(overrides_path) if overrides_path else {}
        self.bag = open_bag(recording)      # BagError (a ValueError): one line, exit 2
        for warning in self.bag.warnings:
            _say_warning(warning)
        self.bag.on_warning = _say_warning   # a damaged chunk found while playing is skipped with a warning
        self.window = playback_window(self.bag.start_ns or 0, round(start_offset * 1e9),
                                      round(duration * 1e9) if duration >= 0 else None,
                                      until_ns if until_ns >= 0 else None)
        self.topics, notes = select_topics(self.bag, topics, clock=bool(self.clock_period_ns),
                                           replay_clock=replay_clock)
        if not replay_clock and (self.clock_topics_all or self.clock_topics) and contract.CLOCK in self.topics:
            self.topics.remove(contract.CLOCK)   # the project's rule: one /clock source, the player's
        for note in notes:
            self.get_logger().info(note)
        self.publishers_by_topic: dict[str, object] = {}
        for topic in list(self.topics):
            type_name = self.bag.types[topic]
            try:
                cls = message_class(type_name)
            except ValueError as exc:
                print(f"{NAME}: warning: {topic} is not played: {exc}", file=sys.stderr, flush=True)
                self.topics.remove(topic)
                continue
            target = remaps.get(topic, topic)
            try:
                self.publishers_by_topic[topic] = self.create_publisher(cls, target,
                                                                        self._qos(topic, target, overrides))
            except Exception as exc:
                raise ValueError(f"cannot publish {topic} as '{target}': "
                                 f"{str(exc).splitlines()[0]}") from None
        unknown = sorted(set(remaps) - set(self.bag.types))
        if unknown:
            self.get_logger().warning("remap of topics not in the recording: " + ", ".join(unknown))
        self.clock_pub = None
        if self.clock_period_ns or self.clock_topics_all or self.clock_topics:
            self.clock_pub = self.create_publisher(Clock, contract.CLOCK, contract.loop_qos())
            self._clock_msg = Clock()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.counts: dict[str, int] = {t: 0 for t in self.topics}
        self.passes = 0
        self.wall_s = 0.0
        self.stopped_by: str | None = None
        self.exit_code = 0

    def _load_overrides(self, path: str) -> dict[str, dict]:
        try:
            with open(path, encoding="utf-8") as stream:
                return load_qos_overrides(load_yaml_text(stream.read(), path))
        except (OSError, YamlFileError) as exc:
            raise ValueError(f"{path}: cannot read the QoS profile overrides ({exc})") from None

    def _qos(self, topic: str, target: str, overrides: dict[str, dict]) -> QoSProfile:
        """rosbag2's choice: the override, else the recorded offer (with this player's history), else the
        project's default for the topic."""
        if topic in overrides:
            self.get_logger().info(f"Overriding QoS profile for topic {topic}")
            return qos_profile(overrides[topic])
        offer, warning = adapted_offer(self.bag.offered_qos_profiles(topic))
        if warning:
            self.get_logger().warning(f"{topic}: {warning}")
        if offer is not None:
            return qos_profile(offer)
        return contract.latched_qos() if target == contract.PLANT_EVENTS else contract.loop_qos()

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        """`paused` may be set while playing (ros2 param set /NODE paused false): the pause/resume control."""
        for parameter in parameters:
            if parameter.name == "paused":
                if parameter.type_ != Parameter.Type.BOOL:
                    return SetParametersResult(successful=False, reason="paused must be true or false")
                self.pause_requested = bool(parameter.value)
        return SetParametersResult(successful=True)

    # -- playback -------------------------------------------------------------
    def publish_clock(self, time_ns: int) -> None:
        contract.set_stamp(self._clock_msg.clock, time_ns)
        self.clock_pub.publish(self._clock_msg)

    def follow_pause(self, schedule: Schedule, now: int) -> None:
        if self.pause_requested and not schedule.paused:
            schedule.pause(now)
            self.get_logger().info("Pausing play.")
        elif not self.pause_requested and schedule.paused:
            schedule.resume(now)
            self.get_logger().info("Resuming play.")

    def wait_until(self, log_time_ns: int, schedule: Schedule, state: dict) -> bool:
        """Sleep, then spin for the last BUSY_WAIT_NS, until the message of *log_time_ns* is due (later by the time
        spent paused); False if asked to stop."""
        periodic = self.clock_pub is not None and self.clock_period_ns
        while True:
            if shutdown.requested:
                return False
            now = time.monotonic_ns()
            if self.pause_requested != schedule.paused:
                self.follow_pause(schedule, now)
            if periodic and now >= state["next_clock"]:
                self.publish_clock(schedule.playback_time_ns(now))
                state["next_clock"] = now + self.clock_period_ns
            if schedule.paused:
                time.sleep(MAX_SLEEP_S if not periodic else min(MAX_SLEEP_S, max(0, state["next_clock"] - now) / 1e9))
                continue
            left = schedule.due_ns(log_time_ns) - now
            if left <= 0:
                return True
            if left > BUSY_WAIT_NS:
                pause = left - BUSY_WAIT_NS
                if periodic:
                    pause = min(pause, max(0, state["next_clock"] - now))
                time.sleep(min(pause / 1e9, MAX_SLEEP_S))

    def wait_for_matches(self) -> bool:
        if not self.wait_for_subscribers:
            return True
        self.get_logger().info(f"waiting for {self.wait_for_subscribers} subscriber(s) "
                               f"on each of {len(self.publishers_by_topic)} topics")
        while not shutdown.requested:
            if all(p.get_subscription_count() >= self.wait_for_subscribers
                   for p in self.publishers_by_topic.values()):
                # Matching is per direction: our writer sees the reader before the reader knows our writer,
                # and what it gets before then arrives only after a heartbeat. Give that side a moment too.
                time.sleep(MATCH_SETTLE_S)
                return True
            time.sleep(0.01)
        return False

    @staticmethod
    def sleep(seconds: float) -> bool:
        """Sleep, in slices that a signal ends; False if asked to stop."""
        end = time.monotonic() + seconds
        while not shutdown.requested and (left := end - time.monotonic()) > 0:
            time.sleep(min(left, MAX_SLEEP_S))
        return not shutdown.requested

    def play_once(self) -> bool:
        """One pass through the recording's window; False if stopped by a signal."""
        start = time.monotonic_ns()
        window = self.window
        schedule = Schedule(window.start_ns, start, self.rate)
        state = {"next_clock": start, "last_clock": None}
        clock_all, clock_topics = self.clock_pub is not None and self.clock_topics_all, self.clock_topics
        publishers = self.publishers_by_topic
        counts = self.counts
        if self.pause_requested:
            self.follow_pause(schedule, start)
        for topic, _type, log_time, data in self.bag.messages(self.topics, start_ns=window.start_ns):
            if window.stops_at(log_time):
                break
            if not self.wait_until(log_time, schedule, state):
                return False
            if (clock_all and log_time != state["last_clock"]) or topic in clock_topics:
                self.publish_clock(log_time)
                state["last_clock"] = log_time
            try:
                publishers[topic].publish(data)
            except Exception as exc:  # rclpy's RCLError: a recorded message the middleware refuses
                self.bag.warn(f"{topic}: skipped a message that cannot be published ({str(exc).splitlines()[0]})")
                continue
            counts[topic] += 1
        return True

    def play(self) -> None:
        if not self.topics:
            print(f"{NAME}: warning: nothing to play", file=sys.stderr, flush=True)
        # The parameter services (and `paused`) answer while playing: a thread spins the node; it waits in
        # rcl_wait, without the GIL, until a request comes.
        executor = SingleThreadedExecutor()
        executor.add_node(self)
        spinner = threading.Thread(target=executor.spin, name="player-services", daemon=True)
        spinner.start()
        set_timer_slack(REALTIME_TIMER_SLACK_NS)  # this thread's sleeps end on time: a short spin is enough
        started = time.monotonic()
        try:
            if self.wait_for_matches():
                started = time.monotonic()
                while self.topics:
                    if not self.sleep(self.delay_s):
                        break
                    done = self.play_once()
                    self.passes += done
                    if not done or not self.loop:
                        break
        finally:
            self.wall_s = time.monotonic() - started
            if shutdown.requested:
                self.stopped_by = {2: "SIGINT", 15: "SIGTERM"}.get(shutdown.signal_number,
                                                                    str(shutdown.signal_number))
            for publisher in self.publishers_by_topic.values():
                publisher.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))
            executor.shutdown(timeout_sec=1.0)
            spinner.join(timeout=1.0)
            print(self.summary(), flush=True)

    def summary(self) -> str:
        total = sum(self.counts.values())
        how = f"stopped by {self.stopped_by}" if self.stopped_by else "done"
        passes = f', {self.passes} pass{"es" if self.passes != 1 else ""}' if self.loop else ""
        per_topic = ", ".join(f"{t}={n}" for t, n in self.counts.items()) or "no topics"
        return (f"{NAME}: {how}: published {total} messages in {self.wall_s:.3f} s "
                f"(rate {self.rate:g}{passes}): {per_topic}")


def main(args: list[str] | None = None) -> int:
    return run_node(PlayerNode, args, spin=lambda node: node.play())


if __name__ == "__main__":
    sys.exit(main())
