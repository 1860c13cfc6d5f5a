"""In-process delivery of the loop topics for composed runs (all nodes in one process).

Why: rclpy has no intra-process communication. Through DDS every publish and
take pays serialization and a transport hand-over, even inside one participant,
which caps a composed run far below the offline loop (docs/performance.md).
Like rclcpp's intra-process manager, a publish here
calls the in-process subscribers' callbacks directly with the message object
(no serialization, no executor wake-up). DDS still gets the message when a
subscriber outside the process is matched (`ros2 topic echo`, an external
recorder), so the run stays observable.

A raw in-process subscription (a composed recorder) gets the message's CDR bytes instead:
the loop publishers hand over the bytes their packer makes (cdr.py) when such a
reader or an outside one is there, which is much cheaper than rclpy's serialize_message.
A values subscription (the loop's own readers: loop_subscriptions.py) gets the numbers the
publisher was given, e.g. a cdr.JointStateFields, and no message at all: filling a rosidl
message runs a Python setter per field on every hop. A loop publisher builds
each form only while some reader wants it.

Limits, by design: in-process subscriptions do not receive messages from
other processes (rclpy cannot ignore local publications, so a DDS twin would
deliver in-process messages twice); callbacks must not keep a reference to the
message, because publishers reuse their message objects.

Nodes create loop publishers and subscriptions with `create_publisher` and
`create_subscription` below; without an active bus (the normal, one node per
process case) these are the plain rclpy ones.
"""
from __future__ import annotations

import time
from collections import defaultdict

from rclpy.serialization import serialize_message

_bus: IntraProcessBus | None = None

# How often a publisher re-checks for subscribers outside the process.
EXTERNAL_CHECK_PERIOD_S = 0.05


class IntraProcessBus:
    def __init__(self):
        self.subscriptions: dict[str, list[IntraSubscription]] = defaultdict(list)
        self.publishers: dict[str, list[IntraPublisher]] = defaultdict(list)


class IntraPublisher:
    def __init__(self, bus: IntraProcessBus, dds_publisher):
        self.bus = bus
        self.dds = dds_publisher
        self.topic_name = dds_publisher.topic_name
        self._readers = bus.subscriptions[self.topic_name]  # the same list object: sees later subscribers
        self._external = 0
        self._next_check = 0.0
        # Which forms of a message someone wants: the loop publishers build only those for publish().
        # Attributes, not properties: they are read on every publish of the fastest loop there is (composed).
        self.needs_cdr = False      # a raw in-process reader, or one outside the process
        self.needs_message = False  # a typed in-process reader
        self.needs_values = False   # a values reader
        bus.publishers[self.topic_name].append(self)
        self.update_needs()

    def update_needs(self) -> None:
        readers = self._readers
        self.needs_cdr = self._external > 0 or any(reader.raw for reader in readers)
        self.needs_values = any(reader.values for reader in readers)
        self.needs_message = any(not (reader.raw or reader.values) for reader in readers)

    def publish(self, msg, cdr: bytes | None = None, values=None) -> None:
        """msg to typed in-process readers, values to values readers, the CDR (serialized from msg if not
        given) to raw and outside ones. A loop publisher passes None for a form nobody wants."""
        for reader in self._readers:
            if reader.raw:
                if cdr is None:
                    cdr = serialize_message(msg)
                reader.callback(cdr)
            elif reader.values:
                if values is None:
                    raise TypeError(f"{self.topic_name}: a values subscription needs a loop publisher "
                                    f"(quartercar_common.loop_publishers)")
                reader.callback(values)
            else:
                reader.callback(msg)
        now = time.monotonic()
        if now >= self._next_check:
            self._external = self.dds.get_subscription_count()
            self._next_check = now + EXTERNAL_CHECK_PERIOD_S
            self.update_needs()
        if self._external:
            data = msg if cdr is None else cdr
            # None: the outside reader matched at this very check, after the publisher chose what to build.
            # It gets the next sample; DDS gives a newly matched volatile reader nothing earlier either.
            if data is not None:
                self.dds.publish(data)

    def get_subscription_count(self) -> int:
        return len(self._readers) + self.dds.get_subscription_count()


class IntraSubscription:
    def __init__(self, bus: IntraProcessBus, topic: str, msg_type, callback, raw: bool = False,
                 values: bool = False):
        if raw and values:
            raise ValueError("a subscription is raw or values, not both")
        self.bus = bus
        self.topic_name = topic
        self.msg_type = msg_type
        self.callback = callback
        self.raw = raw  # the callback gets CDR bytes, as from rclpy's raw subscriptions
        self.values = values  # the callback gets the loop publisher's values (see the module doc)
        bus.subscriptions[topic].append(self)
        self._update_publishers()

    def _update_publishers(self) -> None:
        for publisher in self.bus.publishers[self.topic_name]:
            publisher.update_needs()

    def get_publisher_count(self) -> int:
        return len(self.bus.publishers[self.topic_name])

    def destroy(self) -> None:
        readers = self.bus.subscriptions[self.topic_name]
        if self in readers:
            readers.remove(self)
            self._update_publishers()


def enable() -> IntraProcessBus:
    """Make every loop publisher/subscription created from now on in this process in-process."""
    global _bus
    _bus = IntraProcessBus()
    return _bus


def disable() -> None:
    global _bus
    _bus = None


def active() -> bool:
    return _bus is not None


def create_publisher(node, msg_type, topic: str, qos):
    publisher = node.create_publisher(msg_type, topic, qos)
    return publisher if _bus is None else IntraPublisher(_bus, publisher)


def create_subscription(node, msg_type, topic: str, callback, qos, raw: bool = False, values: bool = False):
    """values=True only on the bus (composed); without one, a values reader is the caller's to build."""
    if _bus is None:
        if values:
            raise ValueError("values subscriptions exist only in a composed run (intra_process.enable())")
        return node.create_subscription(msg_type, topic, callback, qos, raw=raw)
    return IntraSubscription(_bus, topic, msg_type, callback, raw, values)


def destroy_subscription(node, subscription) -> None:
    if isinstance(subscription, IntraSubscription):
        subscription.destroy()
    else:
        node.destroy_subscription(subscription)
