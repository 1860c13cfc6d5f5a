"""quartercar play RUN.mcap: replay a recording's topics with their recorded timing.

Runs the `player` node (quartercar_recording player_node, the same program as
`ros2 run quartercar_recording player_node` and `ros2 bag play`) in place of
this process, so Ctrl-C/SIGTERM and the exit code are the node's. The ROS
environment (ROS_DOMAIN_ID, ...) is inherited. With --foxglove, a bridge node
(quartercar_foxglove) is started first and serves the replay to Foxglove; it
ends with the player.
"""
from __future__ import annotations

from quartercar_foxglove.bridge_core import add_bridge_arguments, bridge_options, connect_line
from quartercar_ros2cli.api import CliError
from quartercar_ros2cli.api.bag import add_play_arguments, exec_player


def add_arguments(parser) -> None:
    add_play_arguments(parser, bag_help="the recording to play", ros2bag=False)
    add_bridge_arguments(parser, "the replay (on the replayed /clock's time with --clock)")


def run(args) -> int:
    options = bridge_options(args)
    try:
        if options:
            from quartercar_scenario.processes import start_foxglove_bridge
            start_foxglove_bridge(options, use_sim_time=args.clock is not None,
                                  extra_args=("--log-level", "warn"))  # its errors only: the line below says where
            print(connect_line(*args.foxglove), flush=True)
        return exec_player(args)
    except CliError as error:  # the player executable is not installed
        raise LookupError(str(error)) from None
