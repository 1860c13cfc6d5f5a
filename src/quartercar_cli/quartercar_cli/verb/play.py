"""quartercar play RUN.mcap: replay a recording's topics with their recorded timing.

Runs the `player` node (quartercar_recording player_node, the same program as
`ros2 run quartercar_recording player_node` and `ros2 bag play`) in place of
this process, so Ctrl-C/SIGTERM and the exit code are the node's. The ROS
environment (ROS_DOMAIN_ID, ...) is inherited.
"""
from __future__ import annotations

from quartercar_ros2cli.api import CliError
from quartercar_ros2cli.api.bag import add_play_arguments, exec_player


def add_arguments(parser) -> None:
    add_play_arguments(parser, bag_help="the recording to play", ros2bag=False)


def run(args) -> int:
    try:
        return exec_player(args)
    except CliError as error:  # the player executable is not installed
        raise LookupError(str(error)) from None
