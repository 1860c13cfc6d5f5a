"""`ros2 param set NODE NAME VALUE [NAME VALUE ...]`, with ros2param's arguments and output."""
from __future__ import annotations

import sys

from quartercar_ros2cli.api import CliError, graph
from quartercar_ros2cli.api.arguments import add_discovery_arguments
from quartercar_ros2cli.api.node import CliNode
from quartercar_ros2cli.api.parameters import RemoteParameters, add_timeout_arguments, parameter_value

HELP = "Set parameter"


def add_arguments(parser) -> None:
    add_discovery_arguments(parser)
    parser.add_argument("node_name", help="Name of the ROS node")
    parser.add_argument("--include-hidden-nodes", action="store_true", help="Consider hidden nodes as well")
    parser.add_argument("params_and_values", nargs="+", metavar="name value",
                        help="Parameter name and value pair(s): name value [name value ...]")
    add_timeout_arguments(parser)


def main(args) -> int:
    if len(args.params_and_values) % 2:
        raise CliError("Parameters must be provided as name/value pairs: name value [name value ...]. "
                       f"Got {len(args.params_and_values)} argument(s).")
    pairs = list(zip(args.params_and_values[::2], args.params_and_values[1::2]))
    values = [(name, parameter_value(text)) for name, text in pairs]
    with CliNode(use_sim_time=args.use_sim_time) as cli:
        node_name = graph.require_node(cli, args.node_name, args.timeout)
        results = RemoteParameters(cli, node_name, args.service_timeout).set(values)
    if len(results) != len(values):
        raise CliError(f"Node '{node_name}' answered {len(results)} results for {len(values)} parameters")
    rc = 0
    for (name, _), result in zip(pairs, results):
        prefix = f"{name}: " if len(pairs) > 1 else ""
        if result.successful:
            print(prefix + "Set parameter successful" + (f": {result.reason}" if result.reason else ""))
        else:
            rc = 1
            print(prefix + "Setting parameter failed" + (f": {result.reason}" if result.reason else ""),
                  file=sys.stderr)
    return rc
