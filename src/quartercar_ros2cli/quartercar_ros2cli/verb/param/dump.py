"""`ros2 param dump NODE`, with ros2param's output: every parameter of the node as a params file (YAML,
`/node: {ros__parameters: ...}`, dotted names nested), which `--params-file` and `quartercar simulate --params` read."""
from __future__ import annotations

import yaml

from quartercar_ros2cli.api import graph
from quartercar_ros2cli.api.arguments import add_discovery_arguments
from quartercar_ros2cli.api.node import CliNode
from quartercar_ros2cli.api.parameters import RemoteParameters, add_timeout_arguments, python_value

HELP = "Show all of the parameters of a node in a YAML file format"


def add_arguments(parser) -> None:
    add_discovery_arguments(parser)
    arg = parser.add_argument("node_name", help="Name of the ROS node")
    arg.completer = graph.complete_node_names
    parser.add_argument("--include-hidden-nodes", action="store_true", help="Consider hidden nodes as well")
    add_timeout_arguments(parser)


def nested(values: dict) -> dict:
    """{'a.b': 1, 'c': 2} -> {'a': {'b': 1}, 'c': 2}: ros2param's layout of dotted names."""
    out: dict = {}
    for name, value in values.items():
        *groups, leaf = name.split(".")
        level = out
        for group in groups:
            level = level.setdefault(group, {})
        level[leaf] = value
    return out


def main(args) -> int:
    with CliNode(use_sim_time=args.use_sim_time) as cli:
        node_name = graph.require_node(cli, args.node_name, args.timeout)
        remote = RemoteParameters(cli, node_name, args.service_timeout)
        names = remote.list()
        values = {name: python_value(value) for name, value in zip(names, remote.get(names))}
    print(yaml.dump({node_name: {"ros__parameters": nested(values)}}, default_flow_style=False))
    return 0
