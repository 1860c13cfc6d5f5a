"""`ros2 node list`, with ros2node's arguments and output."""
from __future__ import annotations

import sys

from quartercar_ros2cli.api import graph
from quartercar_ros2cli.api.arguments import add_discovery_arguments
from quartercar_ros2cli.api.node import CliNode

HELP = "Output a list of available nodes"


def add_arguments(parser) -> None:
    add_discovery_arguments(parser)
    parser.add_argument("-a", "--all", action="store_true", help="Display all nodes even hidden ones")
    parser.add_argument("-c", "--count-nodes", action="store_true",
                        help="Only display the number of nodes discovered")


def main(args) -> int:
    with CliNode(use_sim_time=args.use_sim_time) as cli:
        graph.discover(cli, args.spin_time)
        names = graph.node_names(cli, include_hidden=args.all)
    if args.count_nodes:
        print(len(names))
        return 0
    if len(set(names)) != len(names):
        print("WARNING: Be aware that there are nodes in the graph that share an exact name, "
              "which can have unintended side effects.", file=sys.stderr)
    for name in names:
        print(name)
    return 0
