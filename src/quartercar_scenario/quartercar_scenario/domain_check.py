"""One run, one domain: before a run starts, nobody else drives or feeds the loop on its ROS domain.

Two checks, both before any node of the run exists:
- on this host, a lock per domain held for the run (``RunLock``): two runs given the same ROS_DOMAIN_ID,
  even started at the same instant, cannot both hold it;
- in the graph, no publisher on a topic of the loop or of the run's start protocol (``strangers``): another
  user's run, a run on another host (SUBNET discovery), a node started by hand.

Subscribers are welcome (the Foxglove bridge, `ros2 topic echo`, the ros2 daemon): they do not publish those
topics. No rclpy import at module level: the orchestrator passes its node.
"""
from __future__ import annotations

import fcntl
import os
import time

from quartercar_common import contract
from quartercar_scenario.domain_lease import LOCK_DIRECTORY, participants_on_host, private_directory

# The topics of a run's start protocol, besides the loop's. Not /quartercar/node_exited: an idle orchestrator
# (a Runner between runs) keeps that publisher, and blocks nobody.
START_PROTOCOL_TOPICS = (contract.PLANT_START, contract.RECORDER_METADATA, contract.RECORDER_STATUS,
                         contract.RECORDER_PROGRESS)
GUARDED_TOPICS = (*contract.ALL_TOPIC_TYPES, *START_PROTOCOL_TOPICS)
# With another participant on the domain, how long the graph is watched for its publishers before the run
# starts: discovery on one host takes well under this even on a loaded machine.
DISCOVERY_WAIT_S = 1.0
NAME_WAIT_S = 0.5  # a stranger found: this long at most for the graph to name its node
UNKNOWN_NAME = "_NODE_NAME_UNKNOWN_"  # rmw's node name of an endpoint whose node is not known yet


class DomainTaken(RuntimeError):
    """Another run or a stranger is on the domain; the message says who, in one line."""


class RunLock:
    """An exclusive lock on the domain for one run on this host (a file lock: the kernel drops it with its
    holder, even SIGKILLed). Apart from domain_lease's locks, which choose a free domain and are held by
    whoever leased it (a sweep, the test session) while its runs take this one."""

    def __init__(self, domain_id: int, directory: str = LOCK_DIRECTORY):
        self.domain_id = domain_id
        self.directory = directory
        self._fd: int | None = None

    def acquire(self) -> None:
        private_directory(self.directory)
        fd = os.open(os.path.join(self.directory, f"run-{self.domain_id}.lock"),
                     os.O_CREAT | os.O_RDWR | os.O_NOFOLLOW, 0o600)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise DomainTaken(f"ROS domain {self.domain_id} is taken by another quartercar run on this host: "
                              "wait for it, or choose another ROS_DOMAIN_ID (unset, simulate leases a free one)") \
                from None
        self._fd = fd

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def strangers(node, own_gids: set[bytes]) -> list[str]:
    """'NODE on TOPIC' for every publisher on a guarded topic that is not one of ours (own_gids)."""
    from quartercar_common.sample_origin import endpoint_gid  # noqa: PLC0415 (rclpy)

    found = []
    for topic in GUARDED_TOPICS:
        for info in node.get_publishers_info_by_topic(topic):
            if endpoint_gid(info) not in own_gids:
                # The endpoint can be discovered before the name of its node (rmw's discovery info) arrives.
                name = (f"{info.node_namespace.rstrip('/')}/{info.node_name}" if info.node_name != UNKNOWN_NAME
                        else "a node not named yet")
                found.append(f"{name} on {topic}")
    return found


def guarded_publishers(node) -> set[bytes]:
    """The GIDs of every publisher on a guarded topic: at a run's start, the run's own. A Runner leaves them out
    of its next check: a node of its last run that was SIGKILLed lingers in discovery for a while."""
    from quartercar_common.sample_origin import endpoint_gid  # noqa: PLC0415 (rclpy)

    return {endpoint_gid(info) for topic in GUARDED_TOPICS for info in node.get_publishers_info_by_topic(topic)}


def check_domain(node, domain_id: int, own_gids: set[bytes], others_may_be_here: bool, wait: bool) -> None:
    """Raise DomainTaken if a stranger publishes on the domain's loop topics. others_may_be_here: a live
    participant other than ours may exist (else nothing to check); wait: our participant is new, so the graph is
    watched for DISCOVERY_WAIT_S."""
    if not others_may_be_here:
        return
    deadline = time.monotonic() + (DISCOVERY_WAIT_S if wait else 0.0)
    while True:
        found = strangers(node, own_gids)
        named_by = time.monotonic() + NAME_WAIT_S
        while any("not named yet" in f for f in found) and time.monotonic() < named_by:
            time.sleep(0.02)
            found = strangers(node, own_gids) or found
        if found:
            more = f" and {len(found) - 1} more" if len(found) > 1 else ""
            raise DomainTaken(f"ROS domain {domain_id} is in use: {found[0]}{more}; stop it, or choose another "
                              "ROS_DOMAIN_ID (unset, simulate leases a free one)")
        if time.monotonic() >= deadline:
            return
        time.sleep(0.02)


def check_before_run(domain_id: int, environ, node, make_node, own_gids, last_ports: set[int] | None) -> set[int]:
    """Raise DomainTaken if a live stranger publishes on the domain (check_domain); node: the orchestrator's, or
    None until make_node() makes it. The graph is watched for DISCOVERY_WAIT_S when our node is new or the
    participants on this host changed since last_ports (the set this returns): a newcomer's endpoints may not be
    discovered yet."""
    ports = set(participants_on_host(domain_id))
    others = others_may_be_here(domain_id, environ, ours=0 if node is None else 1, ports=ports)
    wait = node is None or ports != last_ports
    node = node or make_node()
    check_domain(node, domain_id, own_gids(), others, wait)
    return set(participants_on_host(domain_id))


def others_may_be_here(domain_id: int, environ, ours: int, ports=None) -> bool:
    """Whether a live DDS participant other than our `ours` (0 or 1) may be on the domain: discovery reaches
    beyond this host, or more participants than ours hold a discovery port here. Otherwise what the graph shows
    is the ghosts of SIGKILLed processes (their endpoints linger until their lease runs out), which run nothing."""
    reach = environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip().upper()
    return reach not in ("LOCALHOST", "OFF") or len(participants_on_host(domain_id) if ports is None else ports) > ours


def own_gids(publishers) -> set[bytes]:
    """The GIDs of the orchestrator's own publishers (rclpy Publishers), which the check leaves out."""
    from quartercar_common.sample_origin import publisher_gid  # noqa: PLC0415 (rclpy)

    return {gid for gid in map(publisher_gid, publishers) if gid is not None}


class RunIntake:
    """What the orchestrator takes from the run's nodes on one std_msgs/String topic (the plant's events, the
    recorder's status): every message before the run's start, then only those of the publishers on the topic at
    the start; a stranger's are dropped and counted (run_endpoints.py). Taken by take(), never by the executor,
    which would not say who sent them."""

    def __init__(self, node, topic: str, on_message, warn):
        from std_msgs.msg import String  # noqa: PLC0415 (rclpy)

        from quartercar_common.polling import SelfTakenGroup  # noqa: PLC0415 (rclpy)
        from quartercar_common.run_endpoints import RunEndpoints  # noqa: PLC0415

        self._node, self._topic, self._on_message = node, topic, on_message
        self._subscription = node.create_subscription(String, topic, lambda _data: None, contract.latched_qos(),
                                                      raw=True, callback_group=SelfTakenGroup(taken=True))
        self._new_endpoints = lambda: RunEndpoints(warn)
        self.endpoints = self._new_endpoints()

    def open(self) -> None:
        """A new run: every message counts until its start."""
        self.endpoints = self._new_endpoints()

    def start(self) -> None:
        """The run starts: its publisher is the one on the topic now (none seen: every message counts)."""
        from quartercar_common.run_endpoints import graph_publishers  # noqa: PLC0415

        self.open()
        own = graph_publishers(self._node, [self._topic])
        if own[self._topic]:
            self.endpoints.close(own)

    def take(self) -> None:
        from rclpy.serialization import deserialize_message  # noqa: PLC0415 (rclpy)
        from std_msgs.msg import String  # noqa: PLC0415 (rclpy)

        from quartercar_common.polling import take_queued  # noqa: PLC0415 (rclpy)

        for data, info in take_queued(self._subscription, 1000, origin=True):
            if self.endpoints.accepts(self._topic, info["publisher_gid"]):
                self._on_message(deserialize_message(data, String))
