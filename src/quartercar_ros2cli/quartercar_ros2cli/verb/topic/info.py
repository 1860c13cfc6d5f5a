"""`ros2 topic info TOPIC [-v]`, with ros2topic's arguments and output (-v: every endpoint with its QoS, in rclpy's
TopicEndpointInfo form, as ros2cli prints it)."""
from __future__ import annotations

from quartercar_ros2cli.api import CliError, graph
from quartercar_ros2cli.api.arguments import add_discovery_arguments
from quartercar_ros2cli.api.node import CliNode

HELP = "Print information about a topic"


def add_arguments(parser) -> None:
    add_discovery_arguments(parser)
    arg = parser.add_argument("topic_name", help="Name of the ROS topic to get info (e.g. '/chatter')")
    arg.completer = graph.complete_topic_names
    parser.add_argument("--verbose", "-v", action="store_true",
                        help="Prints detailed information like the node name, node namespace, topic type, topic type "
                             "hash, GUID, and QoS Profile of the publishers and subscribers to this topic")


def main(args) -> int:
    with CliNode(use_sim_time=args.use_sim_time) as cli:
        graph.discover(cli, args.spin_time)
        types = graph.topic_types(cli, args.topic_name)
        if not types:
            raise CliError(f"Unknown topic '{args.topic_name}'")
        node = cli.node
        end = "\n\n" if args.verbose else "\n"
        print(f"Type: {types[0] if len(types) == 1 else types}", end=end)
        print(f"Publisher count: {node.count_publishers(args.topic_name)}", end=end)
        if args.verbose:
            for info in node.get_publishers_info_by_topic(args.topic_name):
                print(info, end=end)
        print(f"Subscription count: {node.count_subscribers(args.topic_name)}", end=end)
        if args.verbose:
            for info in node.get_subscriptions_info_by_topic(args.topic_name):
                print(info, end=end)
    return 0
