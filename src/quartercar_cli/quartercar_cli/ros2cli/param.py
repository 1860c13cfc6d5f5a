"""`ros2 param list|get|set`, with ros2param's arguments and output."""
from __future__ import annotations

import sys

from quartercar_cli.ros2cli import CliError, add_discovery_arguments, add_group, verb_main

NODE_TIMEOUT = 5.0  # s to wait for the node to be discovered (ros2cli: 1 s; see api.DISCOVERY_MIN)


def add_command(commands) -> None:
    verbs = add_group(commands, "param", "Various param related sub-commands")

    parser = verbs.add_parser("list", help="Output a list of available parameters",
                              description="Output a list of available parameters")
    add_discovery_arguments(parser)
    parser.add_argument("node_name", nargs="?", help="Name of the ROS node")
    parser.add_argument("--include-hidden-nodes", action="store_true", help="Consider hidden nodes as well")
    parser.add_argument("--param-prefixes", nargs="+", default=[],
                        help="Only list parameters with the provided prefixes")
    parser.add_argument("--param-type", action="store_true", help="Print parameter types with parameter names")
    _add_timeout(parser)
    parser.set_defaults(func=verb_main(_list))

    parser = verbs.add_parser("get", help="Get parameter", description="Get parameter")
    add_discovery_arguments(parser)
    parser.add_argument("node_name", help="Name of the ROS node")
    parser.add_argument("--include-hidden-nodes", action="store_true", help="Consider hidden nodes as well")
    parser.add_argument("parameter_name", help="Name of the parameter")
    parser.add_argument("--hide-type", action="store_true", help="Hide the type information")
    _add_timeout(parser)
    parser.set_defaults(func=verb_main(_get))

    parser = verbs.add_parser("set", help="Set parameter", description="Set parameter")
    add_discovery_arguments(parser)
    parser.add_argument("node_name", help="Name of the ROS node")
    parser.add_argument("--include-hidden-nodes", action="store_true", help="Consider hidden nodes as well")
    parser.add_argument("params_and_values", nargs="+", metavar="name value",
                        help="Parameter name and value pair(s): name value [name value ...]")
    _add_timeout(parser)
    parser.set_defaults(func=verb_main(_set))


def _add_timeout(parser) -> None:
    parser.add_argument("--timeout", metavar="N", type=float, default=NODE_TIMEOUT,
                        help="Wait for N seconds until node becomes available (default %(default)s sec)")
    parser.add_argument("--service-timeout", metavar="N", type=float, default=5.0,
                        help="Maximum time to wait for service response in seconds (default %(default)s)")


def _list(args) -> int:
    from quartercar_cli.ros2cli import api

    with api.CliNode(use_sim_time=args.use_sim_time) as cli:
        if args.node_name:
            nodes = [api.require_node(cli, args.node_name, args.timeout)]
        else:
            cli.discover(args.spin_time)
            nodes = cli.node_names(include_hidden=args.include_hidden_nodes)
        failed = False
        for node_name in nodes:
            services = {name for name, _ in cli.node.get_service_names_and_types()}
            if f"{node_name}/list_parameters" not in services and not args.node_name:
                continue  # a node without parameter services (ros2cli skips them too)
            client = api.ParameterClient(cli, node_name, args.service_timeout)
            try:
                names = client.list(args.param_prefixes)
                types = {}
                if args.param_type and names:
                    types = {d.name: api.type_name(d.type) for d in client.describe(names)}
            except CliError as error:
                print(f"Exception while calling service of node '{node_name}': {error}", file=sys.stderr)
                failed = True
                continue
            if not args.node_name:
                print(f"{node_name}:")
            for name in names:
                print(f"  {name} (type: {types.get(name, 'not set')})" if args.param_type else f"  {name}")
    return 1 if failed else 0


def _get(args) -> int:
    from rcl_interfaces.msg import ParameterType

    from quartercar_cli.ros2cli import api

    with api.CliNode(use_sim_time=args.use_sim_time) as cli:
        node_name = api.require_node(cli, args.node_name, args.timeout)
        values = api.ParameterClient(cli, node_name, args.service_timeout).get([args.parameter_name])
    if not values:
        raise CliError("Parameter not set")
    value = values[0]
    if value.type not in api.TYPE_LABELS:
        raise CliError(f"Unknown parameter type '{value.type}'")
    label = api.TYPE_LABELS[value.type][0]
    if value.type == ParameterType.PARAMETER_NOT_SET:
        print(label if not args.hide_type else None)
        return 0
    python = api.python_value(value)
    print(python if args.hide_type else f"{label} {python}")
    return 0


def _set(args) -> int:
    from quartercar_cli.ros2cli import api

    if len(args.params_and_values) % 2:
        raise CliError("Parameters must be provided as name/value pairs: name value [name value ...]. "
                       f"Got {len(args.params_and_values)} argument(s).")
    pairs = list(zip(args.params_and_values[::2], args.params_and_values[1::2]))
    values = [(name, api.parameter_value(text)) for name, text in pairs]
    with api.CliNode(use_sim_time=args.use_sim_time) as cli:
        node_name = api.require_node(cli, args.node_name, args.timeout)
        results = api.ParameterClient(cli, node_name, args.service_timeout).set(values)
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
