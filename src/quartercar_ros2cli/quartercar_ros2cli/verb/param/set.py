"""`ros2 param set NODE NAME VALUE`, with ros2param's arguments, output and exit codes: a refused value prints
ros2param's "Setting parameter failed: REASON" on stderr and exits 0, as ros2cli does; a missing node exits 1."""
from __future__ import annotations

import sys

from quartercar_ros2cli.api import CliError, graph
from quartercar_ros2cli.api.arguments import add_discovery_arguments
from quartercar_ros2cli.api.node import CliNode
from quartercar_ros2cli.api.parameters import (
    RemoteParameters,
    add_timeout_arguments,
    complete_parameter_names,
    parameter_value,
)

HELP = "Set parameter"


def add_arguments(parser) -> None:
    add_discovery_arguments(parser)
    arg = parser.add_argument("node_name", help="Name of the ROS node")
    arg.completer = graph.complete_node_names
    parser.add_argument("--include-hidden-nodes", action="store_true", help="Consider hidden nodes as well")
    arg = parser.add_argument("parameter_name", help="Name of the parameter")
    arg.completer = complete_parameter_names
    parser.add_argument("value", help="Value of the parameter")
    add_timeout_arguments(parser)


def main(args) -> int:
    value = parameter_value(args.value)
    with CliNode(use_sim_time=args.use_sim_time) as cli:
        node_name = graph.require_node(cli, args.node_name, args.timeout)
        results = RemoteParameters(cli, node_name, args.service_timeout).set([(args.parameter_name, value)])
    if len(results) != 1:
        raise CliError(f"Node '{node_name}' answered {len(results)} results for 1 parameter")
    result = results[0]
    if result.successful:
        print("Set parameter successful" + (f": {result.reason}" if result.reason else ""))
    else:
        print("Setting parameter failed" + (f": {result.reason}" if result.reason else ""), file=sys.stderr)
    return 0
