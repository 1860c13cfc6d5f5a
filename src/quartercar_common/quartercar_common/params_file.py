"""ROS 2 params files (`--params-file FILE`), checked before rclpy reads them.

rclpy's own parser answers a malformed file with an RCLError from C code and no line; this check names
`FILE:LINE`. No rclpy import: the command line checks the files it passes to the nodes.
"""
from __future__ import annotations

from quartercar_common.yaml_file import YamlFile, read_yaml


class ParamsFileError(ValueError):
    """An unreadable or malformed params file: `FILE:LINE: what is wrong`."""


def read_params_document(path: str) -> YamlFile:
    """The params file with the lines of its keys and values, after checking its form; ParamsFileError
    names the file and, where there is one, the line."""
    document = read_yaml(path, error=ParamsFileError, aliases=False)  # rcl refuses aliases
    content = document.data
    if not isinstance(content, dict):
        document.fail((), "params file must map node names to 'ros__parameters'")
    for node_name, section in content.items():
        if not isinstance(section, dict) or "ros__parameters" not in section:
            document.fail((node_name,), f"node '{node_name}' has no 'ros__parameters' mapping", at_key=True)
        if not isinstance(section["ros__parameters"], dict):
            document.fail((node_name, "ros__parameters"), f"'ros__parameters' of '{node_name}' must be a mapping")
    return document


def read_params_file(path: str) -> dict[str, dict]:
    """The parameters of a params file, by node name (`/**` included), after checking its form.

    Parameters
    ----------
    path : str
        A ROS 2 params YAML: `NODE: {ros__parameters: {NAME: VALUE, ...}}` for one or more nodes.

    Returns
    -------
    dict[str, dict]
        {node name: {parameter name: value}}.

    Raises
    ------
    ParamsFileError
        One line naming the file and, where there is one, the line.
    """
    return {node_name: section["ros__parameters"] for node_name, section in read_params_document(path).data.items()}


def check_params_file(path: str) -> None:
    """Raise ParamsFileError naming file and line for an unreadable or malformed params file."""
    read_params_file(path)


def check_params_files(args: list[str]) -> None:
    """check_params_file for every `--params-file FILE` after `--ros-args` in a node's arguments."""
    if "--ros-args" not in args:
        return
    ros_args = args[args.index("--ros-args") + 1:]
    for i, arg in enumerate(ros_args):
        if arg != "--params-file":
            continue
        if i + 1 >= len(ros_args):
            raise ParamsFileError("--params-file needs a file name")
        check_params_file(ros_args[i + 1])
