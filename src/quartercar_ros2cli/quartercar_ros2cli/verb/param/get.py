"""`ros2 param get NODE NAME`, with ros2param's arguments and output."""
from __future__ import annotations

from rcl_interfaces.msg import ParameterType

from quartercar_ros2cli.api import CliError, graph
from quartercar_ros2cli.api.arguments import add_discovery_arguments
from quartercar_ros2cli.api.node import CliNode
from quartercar_ros2cli.api.parameters import (
    TYPE_LABELS,
    RemoteParameters,
    add_timeout_arguments,
    complete_parameter_names,
    python_value,
)

HELP = "Get parameter"


def add_arguments(parser) -> None:
    add_discovery_arguments(parser)
    arg = parser.add_argument("node_name", help="Name of the ROS node")
    arg.completer = graph.complete_node_names
    parser.add_argument("--include-hidden-nodes", action="store_true", help="Consider hidden nodes as well")
    arg = parser.add_argument("parameter_name", help="Name of the parameter")
    arg.completer = complete_parameter_names
    parser.add_argument("--hide-type", action="store_true", help="Hide the type information")
    add_timeout_arguments(parser)


def main(args) -> int:
    with CliNode(use_sim_time=args.use_sim_time) as cli:
        node_name = graph.require_node(cli, args.node_name, args.timeout)
        values = RemoteParameters(cli, node_name, args.service_timeout).get([args.parameter_name])
    if not values:
        raise CliError("Parameter not set")
    value = values[0]
    if value.type not in TYPE_LABELS:
        raise CliError(f"Unknown parameter type '{value.type}'")
    label = TYPE_LABELS[value.type][0]
    if value.type == ParameterType.PARAMETER_NOT_SET:
        print(label if not args.hide_type else None)
        return 0
    python = python_value(value)
    print(python if args.hide_type else f"{label} {python}")
    return 0
