"""A remote node's parameters, through rclpy's AsyncParameterClient, and parameter values as ros2param types them."""
from __future__ import annotations

import array

import numpy
import yaml
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rclpy.parameter_client import AsyncParameterClient

from quartercar_ros2cli.api import CliError, graph
from quartercar_ros2cli.api.node import CliNode

NODE_TIMEOUT = 5.0    # s to wait for the node to be discovered (ros2cli: 1 s; see graph.DISCOVERY_MIN)
SERVICE_WAIT = 5.0    # s to wait for the node's parameter services
SERVICE_TIMEOUT = 5.0  # s to wait for a service's answer

TYPE_LABELS = {
    ParameterType.PARAMETER_BOOL: ("Boolean value is:", "bool_value", "boolean"),
    ParameterType.PARAMETER_INTEGER: ("Integer value is:", "integer_value", "integer"),
    ParameterType.PARAMETER_DOUBLE: ("Double value is:", "double_value", "double"),
    ParameterType.PARAMETER_STRING: ("String value is:", "string_value", "string"),
    ParameterType.PARAMETER_BYTE_ARRAY: ("Byte values are:", "byte_array_value", "byte array"),
    ParameterType.PARAMETER_BOOL_ARRAY: ("Boolean values are:", "bool_array_value", "boolean array"),
    ParameterType.PARAMETER_INTEGER_ARRAY: ("Integer values are:", "integer_array_value", "integer array"),
    ParameterType.PARAMETER_DOUBLE_ARRAY: ("Double values are:", "double_array_value", "double array"),
    ParameterType.PARAMETER_STRING_ARRAY: ("String values are:", "string_array_value", "string array"),
    ParameterType.PARAMETER_NOT_SET: ("Parameter not set.", None, "not set"),
}


def add_timeout_arguments(parser) -> None:
    """ros2param's --timeout (for the node) and --service-timeout (for each answer)."""
    parser.add_argument("--timeout", metavar="N", type=float, default=NODE_TIMEOUT,
                        help="Wait for N seconds until node becomes available (default %(default)s sec)")
    parser.add_argument("--service-timeout", metavar="N", type=float, default=SERVICE_TIMEOUT,
                        help="Maximum time to wait for service response in seconds (default %(default)s)")


def parameter_value(text: str) -> ParameterValue:
    """VALUE of `ros2 param set`, typed as ros2cli does: YAML scalar or list, else string."""
    value = ParameterValue()
    try:
        parsed = yaml.safe_load(text)
    except yaml.YAMLError:
        parsed = text
    if isinstance(parsed, bool):
        value.type, value.bool_value = ParameterType.PARAMETER_BOOL, parsed
    elif isinstance(parsed, int):
        if not -2**63 <= parsed < 2**63:
            raise CliError(f"Integer value out of range: {text}")
        value.type, value.integer_value = ParameterType.PARAMETER_INTEGER, parsed
    elif isinstance(parsed, float):
        value.type, value.double_value = ParameterType.PARAMETER_DOUBLE, parsed
    elif isinstance(parsed, list) and parsed and all(isinstance(v, bool) for v in parsed):
        value.type, value.bool_array_value = ParameterType.PARAMETER_BOOL_ARRAY, parsed
    elif isinstance(parsed, list) and parsed and all(isinstance(v, int) and not isinstance(v, bool) for v in parsed):
        value.type, value.integer_array_value = ParameterType.PARAMETER_INTEGER_ARRAY, parsed
    elif isinstance(parsed, list) and parsed and all(isinstance(v, float) for v in parsed):
        value.type, value.double_array_value = ParameterType.PARAMETER_DOUBLE_ARRAY, parsed
    elif isinstance(parsed, list) and parsed and all(isinstance(v, str) for v in parsed):
        value.type, value.string_array_value = ParameterType.PARAMETER_STRING_ARRAY, parsed
    else:
        value.type, value.string_value = ParameterType.PARAMETER_STRING, text
    return value


def python_value(value: ParameterValue):
    """The value as Python data (arrays as lists), None when not set."""
    attribute = TYPE_LABELS.get(value.type, (None, None, None))[1]
    if attribute is None:
        return None
    result = getattr(value, attribute)
    return list(result) if isinstance(result, (array.array, numpy.ndarray, list, tuple)) else result


def type_name(parameter_type: int) -> str:
    """ros2param's name of a parameter type ('double', 'string array', ...)."""
    return TYPE_LABELS.get(parameter_type, (None, None, f"unknown type {parameter_type}"))[2]


def has_parameter_services(cli: CliNode, node_name: str) -> bool:
    """Whether the graph shows node_name's list_parameters service (nodes may run without them)."""
    return any(name == f"{node_name}/list_parameters" for name, _ in cli.node.get_service_names_and_types())


class RemoteParameters:
    """One remote node's parameters, each call waited on by spinning the command's node.

    Problems (services not found within SERVICE_WAIT, no answer within response_timeout) are CliErrors.
    """

    def __init__(self, cli: CliNode, node_name: str, response_timeout: float | None = None):
        self.cli = cli
        self.response_timeout = response_timeout
        self.client = AsyncParameterClient(cli.node, node_name)

    def _answer(self, call):
        if not self.cli.spin_until(self.client.services_are_ready, SERVICE_WAIT):
            raise CliError("Wait for service timed out")
        return self.cli.spin_until_future(call(), self.response_timeout)

    def list(self, prefixes: list[str] | None = None) -> list[str]:
        """The node's parameter names (those under the prefixes, if any), sorted."""
        return sorted(self._answer(lambda: self.client.list_parameters(list(prefixes or []))).result.names)

    def get(self, names: list[str]) -> list[ParameterValue]:
        return list(self._answer(lambda: self.client.get_parameters(list(names))).values)

    def describe(self, names: list[str]):
        """The ParameterDescriptors of the names."""
        return list(self._answer(lambda: self.client.describe_parameters(list(names))).descriptors)

    def set(self, pairs: list[tuple[str, ParameterValue]]):
        """Set each (name, value); the SetParametersResults, in order."""
        return self.set_parameters([Parameter(name=name, value=value) for name, value in pairs])

    def set_parameters(self, parameters: list[Parameter]):
        """Set each Parameter (one request, not atomically: each is accepted or refused); the results, in order."""
        return list(self._answer(lambda: self.client.set_parameters(list(parameters))).results)


def parameters_from_file(path: str, use_wildcard: bool) -> list[Parameter]:
    """The parameters of a params file (the format `param dump` writes), as ros2param's load reads it: every
    node's `ros__parameters` in the file, those under '/**' first if use_wildcard (rclpy's reader)."""
    from rclpy.parameter import parameter_dict_from_yaml_file
    try:
        return list(parameter_dict_from_yaml_file(path, use_wildcard).values())
    except OSError as error:
        raise CliError(f"Cannot read parameter file '{path}': {error.strerror or error}") from None
    except yaml.YAMLError as error:
        raise CliError(f"Parameter file '{path}' is not valid YAML: {str(error).splitlines()[0]}") from None
    except (RuntimeError, AttributeError, TypeError) as error:  # rclpy: not a params file (ros2cli's message)
        text = str(error).splitlines()[0] if str(error) else "not a ROS parameter file"
        raise CliError(text) from None


def complete_parameter_names(prefix: str = "", parsed_args=None, **_kwargs) -> list[str]:
    """Shell completion of PARAMETER_NAME: the parameters of the node on the line (ros2param's
    ParameterNameCompleter); none if the node does not answer."""
    try:
        with CliNode() as cli:
            node_name = graph.require_node(cli, parsed_args.node_name, parsed_args.timeout)
            names = RemoteParameters(cli, node_name, parsed_args.service_timeout).list()
    except CliError:
        return []
    return [name for name in names if name.startswith(prefix)]

