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
import time

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from quartercar_common import contract
from quartercar_common.node_support import run_node, shutdown

from .player import Schedule, open_bag, parse_remaps, select_topics

NAME = "player"
BUSY_WAIT_NS = 200_000          # the last 0.2 ms before a message is due: spin, don't sleep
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


def _qos(topic: str):
    if topic == contract.PLANT_EVENTS:
        return contract.latched_qos()
    return contract.loop_qos()


class PlayerNode(Node):
    def __init__(self):
        super().__init__(NAME)
        dynamic = ParameterDescriptor(dynamic_typing=True)
        recording = self.declare_parameter("recording", "").value
        rate = self.declare_parameter("rate", 1.0, dynamic).value
        self.loop = bool(self.declare_parameter("loop", False).value)
        topics = self.declare_parameter("topics", Parameter.Type.STRING_ARRAY).value or []
        remap = self.declare_parameter("remap", Parameter.Type.STRING_ARRAY).value or []
        self.clock = bool(self.declare_parameter("clock", False).value)
        clock_hz = self.declare_parameter("clock_frequency", 0.0, dynamic).value
        wait = self.declare_parameter("wait_for_subscribers", 0, dynamic).value
        delay = self.declare_parameter("delay", 0.0, dynamic).value
        if not recording:
            raise ValueError("parameter 'recording' (path of the .mcap file) is required")
        if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not rate > 0:
            raise ValueError(f"parameter 'rate' must be a number > 0, got {rate!r}")
        if isinstance(clock_hz, bool) or not isinstance(clock_hz, (int, float)) or clock_hz < 0:
            raise ValueError(f"parameter 'clock_frequency' must be a number >= 0, got {clock_hz!r}")
        if isinstance(wait, bool) or not isinstance(wait, int) or wait < 0:
            raise ValueError(f"parameter 'wait_for_subscribers' must be an integer >= 0, got {wait!r}")
        if isinstance(delay, bool) or not isinstance(delay, (int, float)) or not delay >= 0:
            raise ValueError(f"parameter 'delay' must be a number of seconds >= 0, got {delay!r}")
        self.delay_s = float(delay)
        self.rate = float(rate)
        self.clock_period_ns = int(1e9 / clock_hz) if clock_hz else 0
        self.wait_for_subscribers = wait
        remaps = parse_remaps(remap)
        self.bag = open_bag(recording)      # BagError (a ValueError): one line, exit 2
        for warning in self.bag.warnings:
            print(f"{NAME}: warning: {warning}", file=sys.stderr, flush=True)
        self.topics, notes = select_topics(self.bag, topics, clock=self.clock)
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
                self.publishers_by_topic[topic] = self.create_publisher(cls, target, _qos(target))
            except Exception as exc:
                raise ValueError(f"cannot publish {topic} as '{target}': "
                                 f"{str(exc).splitlines()[0]}") from None
        unknown = sorted(set(remaps) - set(self.bag.types))
        if unknown:
            self.get_logger().warning("remap of topics not in the recording: " + ", ".join(unknown))
        self.clock_pub = None
        if self.clock:
            self.clock_pub = self.create_publisher(Clock, contract.CLOCK, contract.loop_qos())
            self._clock_msg = Clock()
        self.counts: dict[str, int] = {t: 0 for t in self.topics}
        self.passes = 0
        self.wall_s = 0.0
        self.stopped_by: str | None = None
        self.exit_code = 0

    # -- playback -------------------------------------------------------------
    def publish_clock(self, time_ns: int) -> None:
        contract.set_stamp(self._clock_msg.clock, time_ns)
        self.clock_pub.publish(self._clock_msg)

    def wait_until(self, due_ns: int, schedule: Schedule, state: dict) -> bool:
        """Sleep, then spin for the last 0.2 ms, until *due_ns*; False if asked to stop."""
        periodic = self.clock_pub is not None and self.clock_period_ns
        while True:
            if shutdown.requested:
                return False
            now = time.monotonic_ns()
            if periodic and now >= state["next_clock"]:
                self.publish_clock(schedule.playback_time_ns(now))
                state["next_clock"] = now + self.clock_period_ns
            left = due_ns - now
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
        """One pass through the recording; False if stopped by a signal."""
        start = time.monotonic_ns()
        schedule = None
        state = {"next_clock": start, "last_clock": None}
        per_message_clock = self.clock_pub is not None and not self.clock_period_ns
        publishers = self.publishers_by_topic
        counts = self.counts
        for topic, _type, log_time, data in self.bag.messages(self.topics):
            if schedule is None:
                first = self.bag.start_ns if self.bag.start_ns is not None else log_time
                schedule = Schedule(min(first, log_time), start, self.rate)
            if not self.wait_until(schedule.due_ns(log_time), schedule, state):
                return False
            if per_message_clock and log_time != state["last_clock"]:
                self.publish_clock(log_time)
                state["last_clock"] = log_time
            publishers[topic].publish(data)
            counts[topic] += 1
        return True

    def play(self) -> None:
        if not self.topics:
            print(f"{NAME}: warning: nothing to play", file=sys.stderr, flush=True)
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
