"""`ros2 param list [NODE]`, with ros2param's arguments and output."""
from __future__ import annotations

import sys

from quartercar_ros2cli.api import CliError, graph
from quartercar_ros2cli.api.arguments import add_discovery_arguments
from quartercar_ros2cli.api.node import CliNode
from quartercar_ros2cli.api.parameters import (
    RemoteParameters,
    add_timeout_arguments,
    has_parameter_services,
    type_name,
)

HELP = "Output a list of available parameters"


def add_arguments(parser) -> None:
    add_discovery_arguments(parser)
    arg = parser.add_argument("node_name", nargs="?", help="Name of the ROS node")
    arg.completer = graph.complete_node_names
    parser.add_argument("--include-hidden-nodes", action="store_true", help="Consider hidden nodes as well")
    parser.add_argument("--param-prefixes", nargs="+", default=[],
                        help="Only list parameters with the provided prefixes")
    parser.add_argument("--param-type", action="store_true", help="Print parameter types with parameter names")
    add_timeout_arguments(parser)


def main(args) -> int:
    with CliNode(use_sim_time=args.use_sim_time) as cli:
        if args.node_name:
            nodes = [graph.require_node(cli, args.node_name, args.timeout)]
        else:
            graph.discover(cli, args.spin_time)
            nodes = graph.node_names(cli, include_hidden=args.include_hidden_nodes)
        failed = False
        for node_name in nodes:
            if not args.node_name and not has_parameter_services(cli, node_name):
                continue  # a node without parameter services (ros2cli skips them too)
            remote = RemoteParameters(cli, node_name, args.service_timeout)
            try:
                names = remote.list(args.param_prefixes)
                types = {}
                if args.param_type and names:
                    types = {d.name: type_name(d.type) for d in remote.describe(names)}
            except CliError as error:
                print(f"Exception while calling service of node '{node_name}': {error}", file=sys.stderr)
                failed = True
                continue
            if not args.node_name:
                print(f"{node_name}:")
            for name in names:
                print(f"  {name} (type: {types.get(name, 'not set')})" if args.param_type else f"  {name}")
    return 1 if failed else 0
