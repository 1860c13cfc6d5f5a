"""`ros2 param load NODE FILE [--no-use-wildcard]`, with ros2param's arguments, output and exit codes: each
parameter of the file is set on the node; "Set parameter NAME successful" on stdout, or "Set parameter NAME failed:
REASON" on stderr for one the node refuses (exit 0 either way, as ros2cli); a missing node exits 1."""
from __future__ import annotations

import sys

from quartercar_ros2cli.api import CliError, graph
from quartercar_ros2cli.api.arguments import add_discovery_arguments
from quartercar_ros2cli.api.node import CliNode
from quartercar_ros2cli.api.parameters import RemoteParameters, add_timeout_arguments, parameters_from_file

HELP = "Load parameter file for a node"


def add_arguments(parser) -> None:
    add_discovery_arguments(parser)
    arg = parser.add_argument("node_name", help="Name of the ROS node")
    arg.completer = graph.complete_node_names
    parser.add_argument("--include-hidden-nodes", action="store_true", help="Consider hidden nodes as well")
    parser.add_argument("parameter_file", help="Parameter file")
    parser.add_argument("--no-use-wildcard", action="store_true",
                        help="Do not load parameters in the '/**' namespace into the node")
    add_timeout_arguments(parser)


def main(args) -> int:
    with CliNode(use_sim_time=args.use_sim_time) as cli:
        node_name = graph.require_node(cli, args.node_name, args.timeout)
        parameters = parameters_from_file(args.parameter_file, use_wildcard=not args.no_use_wildcard)
        results = RemoteParameters(cli, node_name, args.service_timeout).set_parameters(parameters)
    if len(results) != len(parameters):
        raise CliError("Not all parameters set")
    for parameter, result in zip(parameters, results):
        if result.successful:
            print(f"Set parameter {parameter.name} successful" + (f": {result.reason}" if result.reason else ""))
        else:
            print(f"Set parameter {parameter.name} failed" + (f": {result.reason}" if result.reason else ""),
                  file=sys.stderr)
    return 0
