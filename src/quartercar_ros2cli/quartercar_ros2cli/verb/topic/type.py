"""`ros2 topic type TOPIC`, with ros2topic's output: the type(s), one a line; exit 1 for an unknown topic."""
from __future__ import annotations

from quartercar_ros2cli.api import graph
from quartercar_ros2cli.api.arguments import add_discovery_arguments
from quartercar_ros2cli.api.node import CliNode

HELP = "Print a topic's type"


def add_arguments(parser) -> None:
    add_discovery_arguments(parser)
    arg = parser.add_argument("topic_name", help="Name of the ROS topic to get type (e.g. '/chatter')")
    arg.completer = graph.complete_topic_names


def main(args) -> int:
    with CliNode(use_sim_time=args.use_sim_time) as cli:
        graph.discover(cli, args.spin_time)
        types = graph.topic_types(cli, args.topic_name)
    for name in types:
        print(name)
    return 0 if types else 1
