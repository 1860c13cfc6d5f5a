"""`ros2 node info NODE`, with ros2node's arguments and output."""
from __future__ import annotations

import sys

from quartercar_ros2cli.api import CliError, graph
from quartercar_ros2cli.api.arguments import add_discovery_arguments
from quartercar_ros2cli.api.node import CliNode

HELP = "Output information about a node"


def add_arguments(parser) -> None:
    add_discovery_arguments(parser)
    arg = parser.add_argument("node_name", help="Fully qualified node name to request information")
    arg.completer = graph.complete_node_names
    parser.add_argument("--include-hidden", action="store_true",
                        help="Display hidden topics, services, and actions as well")


def main(args) -> int:
    with CliNode(use_sim_time=args.use_sim_time) as cli:
        graph.discover(cli, args.spin_time)
        count = graph.node_names(cli, include_hidden=True).count(args.node_name)
        if not count:
            raise CliError(f"Unable to find node '{args.node_name}'")
        if count > 1:
            print(f'There are {count} nodes in the graph with the exact name "{args.node_name}". '
                  "You are seeing information about only one of them.", file=sys.stderr)
        sections = graph.node_endpoints(cli, args.node_name, args.include_hidden)
    print(args.node_name)
    for title, endpoints in sections:
        print(f"  {title}:")
        print(*[f"    {name}: {', '.join(types)}" for name, types in endpoints], sep="\n")
    return 0
