"""The ROS graph as the command's node sees it: discovery, node and topic names, a topic's type."""
from __future__ import annotations

import time

from rclpy.expand_topic_name import expand_topic_name
from rclpy.validate_full_topic_name import validate_full_topic_name

from quartercar_ros2cli.api import CliError
from quartercar_ros2cli.api.message import get_message_class
from quartercar_ros2cli.api.node import HIDDEN_PREFIX, POLL, CliNode

# A first contact that is missed is made at the peer's next announcement, every 0.5 s in the project's
# Fast DDS profile (3 s in Fast DDS's own): the quiet spell outlasts one announcement period.
# Measured in this package's README.
DISCOVERY_MIN = 1.0     # s: look at the graph at least this long ...
DISCOVERY_QUIET = 0.6   # s: ... then answer once it has not changed for this long ...
DISCOVERY_MAX = 3.0     # s: ... and in any case after this long


def fully_qualified(name: str, namespace: str) -> str:
    return namespace.rstrip("/") + "/" + name


def is_hidden(name: str) -> bool:
    """ros2cli's rule: any token of the name starting with '_'."""
    return any(token.startswith(HIDDEN_PREFIX) for token in name.split("/"))


def absolute_name(name: str) -> str:
    return name if name.startswith("/") else "/" + name


def _signature(cli: CliNode):
    return (tuple(sorted(cli.node.get_node_names_and_namespaces())),
            tuple(sorted((n, tuple(t)) for n, t in cli.node.get_topic_names_and_types())))


def discover(cli: CliNode, spin_time: float | None = None) -> None:
    """Wait for DDS discovery: a fixed spin_time if given, else until the graph is quiet.

    ros2cli without its daemon spins a fixed 0.5 s, which can miss nodes
    whose first announcement was lost; waiting for a quiet graph (at least
    1 s, at most 3 s) waits out one more announcement. There is no daemon
    to remember the graph.
    """
    if spin_time is not None:
        cli.spin_for(max(0.0, spin_time - (time.monotonic() - cli.started)))
        return
    last, changed = _signature(cli), time.monotonic()
    while cli.ok():
        now = time.monotonic()
        elapsed = now - cli.started
        if elapsed >= DISCOVERY_MAX or (elapsed >= DISCOVERY_MIN and now - changed >= DISCOVERY_QUIET):
            return
        cli.spin_once(POLL)
        signature = _signature(cli)
        if signature != last:
            last, changed = signature, time.monotonic()


def node_names(cli: CliNode, include_hidden: bool = False) -> list[str]:
    """The fully qualified names of the nodes discovered so far, sorted."""
    names = [fully_qualified(name, namespace) for name, namespace in cli.node.get_node_names_and_namespaces()]
    return sorted(n for n in names if include_hidden or not is_hidden(n))


def require_node(cli: CliNode, node_name: str, timeout: float) -> str:
    """The node's absolute name once it is discovered (hidden or not), else CliError('Node not found')."""
    name = absolute_name(node_name)
    if not cli.spin_until(lambda: name in node_names(cli, include_hidden=True), timeout):
        raise CliError("Node not found")
    return name


def node_endpoints(cli: CliNode, full_name: str, include_hidden: bool = False) -> list[tuple[str, list]]:
    """ros2node's sections of one node, in its order: (title, [(name, types), ...]) for its subscribers,
    publishers, service servers and clients, action servers and clients."""
    from rclpy.action import graph as action_graph

    namespace, name = full_name.rsplit("/", 1)
    namespace = namespace or "/"
    node = cli.node
    sections = (("Subscribers", node.get_subscriber_names_and_types_by_node),
                ("Publishers", node.get_publisher_names_and_types_by_node),
                ("Service Servers", node.get_service_names_and_types_by_node),
                ("Service Clients", node.get_client_names_and_types_by_node),
                ("Action Servers", lambda n, ns: action_graph.get_action_server_names_and_types_by_node(node, n, ns)),
                ("Action Clients", lambda n, ns: action_graph.get_action_client_names_and_types_by_node(node, n, ns)))
    return [(title, [(endpoint, types) for endpoint, types in names_and_types(name, namespace)
                     if include_hidden or not is_hidden(endpoint)])
            for title, names_and_types in sections]


def topic_names_and_types(cli: CliNode, include_hidden: bool = False) -> list[tuple[str, list[str]]]:
    """(topic, its sorted types) of the topics discovered so far, sorted by name."""
    return sorted((name, sorted(types)) for name, types in cli.node.get_topic_names_and_types()
                  if include_hidden or not is_hidden(name))


def topic_types(cli: CliNode, topic: str) -> list[str]:
    return dict(cli.node.get_topic_names_and_types()).get(topic, [])


def topic_message_class(cli: CliNode, topic: str, given: str | None, wait: float | None):
    """The message class for topic: the given type, else the one type it is published with.

    Without a given type, wait up to `wait` seconds (None: forever) for the topic to be discovered.
    """
    if given:
        return get_message_class(given)
    cli.spin_until(lambda: bool(topic_types(cli, topic)), wait)
    types = topic_types(cli, topic)
    if not types:
        raise CliError(f"Could not determine the type for the passed topic '{topic}' "
                       "(it is not published; pass the type as second argument to wait for it)")
    if len(types) > 1:
        raise CliError(f"Cannot echo topic '{topic}', as it contains more than one type: [{', '.join(types)}]")
    return get_message_class(types[0])


def wait_for_publishers(cli: CliNode, topic: str, timeout: float | None) -> bool:
    """Whether the topic has a publisher, waiting up to `timeout` seconds (None: forever) for one to be discovered.

    A subscription that adapts its QoS to the publishers (qos.subscription_qos) is made after this: made
    before, it is VOLATILE and gets nothing a TRANSIENT_LOCAL (latched) publisher sent before it matched."""
    return cli.spin_until(lambda: bool(cli.node.get_publishers_info_by_topic(topic)), timeout)


def expand_topic(cli: CliNode, topic: str) -> str:
    """The topic's fully qualified name, relative to the command's node; CliError if it is invalid."""
    try:
        expanded = expand_topic_name(topic, cli.node.get_name(), cli.node.get_namespace())
        validate_full_topic_name(expanded)
    except Exception as error:  # InvalidTopicNameException, ValueError
        reason = str(error).splitlines()[0].split(", at /")[0]
        raise CliError(f"Invalid topic name '{topic}': {reason}") from None
    return expanded


# Shell completion (argcomplete calls a completer with prefix, action, parser and parsed_args): what the graph
# has, as ros2cli's NodeNameCompleter and TopicNameCompleter offer it.
def complete_node_names(parsed_args=None, **_kwargs) -> list[str]:
    """The nodes in the graph (hidden ones with --include-hidden-nodes), for NODE_NAME."""
    with CliNode() as cli:
        discover(cli, getattr(parsed_args, "spin_time", None))
        return node_names(cli, include_hidden=bool(getattr(parsed_args, "include_hidden_nodes", False)))


def complete_topic_names(parsed_args=None, **_kwargs) -> list[str]:
    """The topics in the graph (hidden ones with --include-hidden-topics), for TOPIC_NAME."""
    with CliNode() as cli:
        discover(cli, getattr(parsed_args, "spin_time", None))
        hidden = bool(getattr(parsed_args, "include_hidden_topics", False))
        return [name for name, _types in topic_names_and_types(cli, include_hidden=hidden)]

