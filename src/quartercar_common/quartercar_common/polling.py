"""Busy-polled receive for lockstep runs across processes.

Why: an executor hands every message over twice, from Fast DDS's receive thread to the
executor's thread, and each hand-over is a sleep and a wake-up; on two cores that is much
of a lockstep round trip. A node that takes straight from its readers finds the message
the moment the receive thread stored it. Lockstep is the only case where this pays: its
next message comes as soon as the peer is done, while in real time it comes at the next
period anyway. So nodes poll only on sim time (``use_sim_time``, which simulate sets in
lockstep), only for ``POLL_WINDOW_S`` after their last message (an idle node sleeps in
its executor), and they yield the core on every empty poll. A node opts out with
``polls_in_lockstep = False``: the per-corner controllers and per-track roads of a half or
full car do, because seven pollers on two cores cost more than they save (docs/performance.md).

A polling node runs on rclpy's SingleThreadedExecutor, not the EventsExecutor: the events
one queues an event for every message that arrives, and a message taken here would leave it
a stale event (its queue grew by 3 per step, and a parameter request waited behind them).
The executor serves services and parameters, spun without waiting every ``SERVICE_SPIN_S``
while polling, and it wakes the node when a message comes after an idle spell.
"""
from __future__ import annotations

import os
import time

from rclpy.callback_groups import CallbackGroup
from rclpy.executors import SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

from quartercar_common import intra_process
from quartercar_common.sample_origin import origin_known, take_with_origin

InvalidHandle = _rclpy.InvalidHandle

POLL_WINDOW_S = 0.002   # a lockstep peer answers well within this; after it, sleep in the executor
SERVICE_SPIN_S = 0.1    # services and parameter changes are served this often while polling
IDLE_SPIN_S = 1.0       # a node whose PendingWork sees nothing still spins its executor this often


def take_queued(subscription, limit: int, origin: bool = False):
    """Yield (CDR bytes, message info) of up to `limit` samples waiting in a raw subscription's reader, oldest
    first, without an executor: a node that drains its readers in bulk (the recorder, the Foxglove bridge).
    origin: the info also has the sample's publisher_gid (sample_origin.py)."""
    handle = subscription.handle
    for _ in range(limit):
        if origin:
            got = take_with_origin(subscription)
        else:
            with handle:
                got = handle.take_message(subscription.msg_type, True)
        if got is None:
            return
        yield got


class SelfTakenGroup(CallbackGroup):
    """The callback group of subscriptions a node takes itself (Poller, take_queued) once `taken` is set: an
    executor then neither waits on them nor takes from them, so every sample passes the node's check of who
    published it (run_endpoints.py), which a sample taken by the executor would bypass."""

    def __init__(self, taken: bool = False):
        super().__init__()
        self.taken = taken

    def can_execute(self, entity) -> bool:
        return not self.taken

    def beginning_execution(self, entity) -> bool:
        return not self.taken

    def ending_execution(self, entity) -> None:
        pass


class ReaderWait:
    """Block until one of the subscriptions' readers has a sample, without taking it."""

    def __init__(self, subscriptions, context):
        self._handles = [s.handle for s in subscriptions]
        self._wait_set = _rclpy.WaitSet(len(self._handles), 0, 0, 0, 0, 0, context.handle) if self._handles else None

    def wait(self, seconds: float) -> None:
        if self._wait_set is None:  # no readers: nothing can arrive
            time.sleep(seconds)
            return
        self._wait_set.clear_entities()
        for handle in self._handles:
            self._wait_set.add_subscription(handle)
        self._wait_set.wait(int(seconds * 1e9))


class PendingWork:
    """Whether a node has work for its executor: a service request, a client's response, a due timer or a sample on
    a subscription the executor serves (not one a Poller takes), seen on one wait set of those entities, without a
    spin.

    Why: an executor's spin_once builds a wait set of every entity of the node in Python each time, which costs a
    realtime step much of its margin; a node that serves its services every SERVICE_SPIN_S nearly always has
    nothing to serve. Guard conditions and waitables (QoS events) are not looked at: spin anyway every
    IDLE_SPIN_S."""

    KINDS = ("subscription", "service", "client", "timer")

    def __init__(self, node):
        self._node = node
        self._entities: tuple = ()
        self._wait_set = None

    def ready(self) -> bool:
        node = self._node
        entities = (tuple(s for s in node.subscriptions if s.callback_group.can_execute(s)), tuple(node.services),
                    tuple(node.clients), tuple(node.timers))
        try:
            if entities != self._entities:
                subscriptions, services, clients, timers = entities
                self._wait_set = _rclpy.WaitSet(len(subscriptions), 0, len(timers), len(clients), len(services), 0,
                                                node.context.handle)
                self._entities = entities
            wait_set = self._wait_set
            wait_set.clear_entities()
            for kind, group in zip(self.KINDS, entities):
                add = getattr(wait_set, f"add_{kind}")
                for entity in group:
                    add(entity.handle)
            wait_set.wait(0)
        except InvalidHandle:  # destroyed meanwhile: let the executor sort it out
            return True
        return any(wait_set.get_ready_entities(kind) for kind in self.KINDS)


class Poller:
    """Takes what is waiting in the given subscriptions' readers and runs their callbacks (a raw
    subscription's callback gets the CDR bytes, as from an executor: loop_subscriptions.py).

    admits(topic, publisher_gid) -> bool, if given, sees every raw sample first: one it refuses is dropped
    (run_endpoints.RunEndpoints.accepts)."""

    def __init__(self, subscriptions, context=None, admits=None):
        # In the node's order: rclpy's TimeSource reader comes first, so a callback that reads the node's
        # clock sees the step's /clock whenever it has arrived (serving it last measured no faster).
        self._readers = [(s.handle, s.msg_type, s.raw, s.callback, s) for s in subscriptions
                         if s._callback_type == s.CallbackType.MessageOnly]
        self._admits = admits
        if admits is not None:
            origin_known()  # loads rcl's bindings now: the first take must not pay for it within a step
        self._context = context
        self._waiter = ReaderWait([r[4] for r in self._readers], context) if context is not None else None

    @property
    def empty(self) -> bool:
        return not self._readers

    def take_ready(self) -> int:
        """Run the callback of the first reader (in the node's order) that has a message: 1, or 0."""
        admits = self._admits
        for reader in self._readers:
            handle, msg_type, raw, callback, subscription = reader
            try:
                if raw and admits is not None:
                    got = take_with_origin(subscription)
                    if got is not None and not admits(subscription.topic_name, got[1]["publisher_gid"]):
                        return 1  # taken and dropped
                else:
                    with handle:
                        got = handle.take_message(msg_type, raw)
            except InvalidHandle:  # destroyed meanwhile (use_sim_time switched off drops the TimeSource's)
                self._readers.remove(reader)
                if self._context is not None:
                    self._waiter = ReaderWait([r[4] for r in self._readers], self._context)
                return 0
            if got is not None:
                callback(got[0])
                return 1
        return 0

    def wait(self, seconds: float) -> None:
        """Block until one of the readers has a message or `seconds` have passed, then take all that is waiting
        (the Poller needs the node's context for this)."""
        if self._waiter is None:  # no context: nothing to wait on
            time.sleep(seconds)
            return
        self._waiter.wait(seconds)
        while self.take_ready():
            pass

    def poll(self, done, seconds: float) -> bool:
        """Take and dispatch until done() or `seconds` have passed; the core is yielded on each empty poll."""
        end = time.perf_counter() + seconds
        while not done():
            if not self.take_ready():
                if time.perf_counter() >= end:
                    return False
                os.sched_yield()
        return True


def on_sim_time(node) -> bool:
    return node.has_parameter("use_sim_time") and bool(node.get_parameter("use_sim_time").value)


def polls(node) -> bool:
    """Whether node_support.spin_events will busy-poll this node (decided once, at the start)."""
    return not intra_process.active() and on_sim_time(node) and getattr(node, "polls_in_lockstep", True)


def takes_raw(node) -> bool:
    """Whether node_support.spin_events takes this node's messages itself (spin_polling or spin_waiting), so
    that its loop subscriptions can be raw and decode the CDR themselves (loop_subscriptions.py)."""
    return not intra_process.active()


def spin_polling(node, stop) -> None:
    """Spin `node` until stop(): block in a SingleThreadedExecutor, and after each message poll
    the node's subscriptions for POLL_WINDOW_S (see the module doc)."""
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop():
            executor.spin_once(timeout_sec=0.1)
            poller = Poller(node.subscriptions)  # rebuilt: subscriptions come and go between runs
            last = next_service_spin = time.perf_counter()
            while not stop():
                now = time.perf_counter()
                if poller.take_ready():
                    last = now
                elif now - last > POLL_WINDOW_S:
                    break
                else:
                    os.sched_yield()
                if now >= next_service_spin:
                    executor.spin_once(timeout_sec=0.0)
                    next_service_spin = now + SERVICE_SPIN_S
    finally:
        executor.remove_node(node)


def spin_waiting(node, stop) -> None:
    """Spin `node` until stop(): block on a wait set of its subscriptions until one has a message, take
    what is waiting, and serve services, parameters and timers every SERVICE_SPIN_S (when PendingWork sees one
    due, or after IDLE_SPIN_S).

    Why: off lockstep a message comes at the next period anyway, so nothing is gained by polling, and an
    executor's spin builds a wait set of every entity of the node (its parameter services too) and
    hands each message from thread to thread. This waits only for the loop's readers and takes straight
    from them; a node that waits uses its core for nothing else.
    """
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    pending, next_idle_spin = PendingWork(node), 0.0
    try:
        while not stop():
            now = time.monotonic()
            if now >= next_idle_spin or pending.ready():
                executor.spin_once(timeout_sec=0.0)  # services, parameters, timers; also takes a message if due
                next_idle_spin = now + IDLE_SPIN_S
            poller = Poller(node.subscriptions, node.context)  # rebuilt: subscriptions come and go
            if poller.empty:
                executor.spin_once(timeout_sec=SERVICE_SPIN_S)
                continue
            end = time.monotonic() + SERVICE_SPIN_S
            while not stop() and (left := end - time.monotonic()) > 0:
                poller.wait(left)
    finally:
        executor.remove_node(node)
