"""`ros2 param describe NODE NAME [NAME ...]`, with ros2param's arguments and output (type, description, constraints:
read-only, range; what `quartercar_common.settings` declares for every parameter)."""
from __future__ import annotations

from quartercar_ros2cli.api import graph
from quartercar_ros2cli.api.arguments import add_discovery_arguments
from quartercar_ros2cli.api.node import CliNode
from quartercar_ros2cli.api.parameters import (
    RemoteParameters,
    add_timeout_arguments,
    complete_parameter_names,
    type_name,
)

HELP = "Show descriptive information about declared parameters"


def add_arguments(parser) -> None:
    add_discovery_arguments(parser)
    arg = parser.add_argument("node_name", help="Name of the ROS node")
    arg.completer = graph.complete_node_names
    parser.add_argument("--include-hidden-nodes", action="store_true", help="Consider hidden nodes as well")
    arg = parser.add_argument("parameter_names", nargs="+", help="Names of the parameters")
    arg.completer = complete_parameter_names
    add_timeout_arguments(parser)


def descriptor_lines(descriptor) -> list[str]:
    """ros2param's lines for one ParameterDescriptor."""
    lines = [f"Parameter name: {descriptor.name}", f"  Type: {type_name(descriptor.type)}"]
    if descriptor.description:
        lines.append(f"  Description: {descriptor.description}")
    lines.append("  Constraints:")
    if descriptor.read_only:
        lines.append("    Read only: true")
    ranges = list(descriptor.floating_point_range) + list(descriptor.integer_range)
    if ranges:
        lines += [f"    Min value: {ranges[0].from_value}", f"    Max value: {ranges[0].to_value}"]
        if ranges[0].step:
            lines.append(f"    Step: {ranges[0].step}")
    if descriptor.additional_constraints:
        lines.append(f"    Additional constraints: {descriptor.additional_constraints}")
    return lines


def main(args) -> int:
    with CliNode(use_sim_time=args.use_sim_time) as cli:
        node_name = graph.require_node(cli, args.node_name, args.timeout)
        descriptors = RemoteParameters(cli, node_name, args.service_timeout).describe(args.parameter_names)
    for descriptor in descriptors:
        print("\n".join(descriptor_lines(descriptor)))
    return 0
