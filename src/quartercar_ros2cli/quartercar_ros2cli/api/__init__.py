"""Small helpers over rclpy behind the `ros2` verbs; the verbs parse arguments and print.

- `node`: the command's own hidden node and its executor (spinning with timeouts)
- `graph`: discovery, node and topic names, a topic's message type
- `message`: message classes, messages to YAML/CSV, YAML values into messages, the --filter predicate
- `qos`: QoS profiles from the command line, and the one a subscription should use
- `parameters`: a remote node's parameters (rclpy's AsyncParameterClient), parameter values
- `rate`: `topic hz`'s rate meter
- `bag`: the recorder and player command lines (rosbag2's play options), `bag info`'s text
- `interface`: interface definition files and `interface show`'s lines
- `arguments`: argparse types and the options several verbs share

Problems are raised as CliError, with the one line the user sees.
"""
from __future__ import annotations


class CliError(Exception):
    """A user-facing problem; its message is printed on one line, without traceback."""
