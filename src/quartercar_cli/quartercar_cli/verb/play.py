"""quartercar play RUN.mcap: replay a recording's topics with their recorded timing.

Runs the `player` node (quartercar_recording player_node, the same program as
`ros2 run quartercar_recording player_node` and `ros2 bag play`) in place of
this process, so Ctrl-C/SIGTERM and the exit code are the node's. The ROS
environment (ROS_DOMAIN_ID, ...) is inherited. With --foxglove, a bridge node
(quartercar_foxglove) is started first and serves the replay to Foxglove; it
ends with the player.
"""
from __future__ import annotations

from quartercar_foxglove.bridge_core import address_argument, connect_line
from quartercar_ros2cli.api import CliError
from quartercar_ros2cli.api.bag import add_play_arguments, exec_player


def add_arguments(parser) -> None:
    add_play_arguments(parser, bag_help="the recording to play", ros2bag=False)
    parser.add_argument("--foxglove", type=address_argument, metavar="[HOST:]PORT",
                        help="serve the replay live to Foxglove on ws://HOST:PORT (HOST default 127.0.0.1); "
                             "on the replayed /clock's time with --clock (docs/foxglove.md)")


def run(args) -> int:
    try:
        if args.foxglove:
            from quartercar_scenario.runner import start_foxglove_bridge
            start_foxglove_bridge(*args.foxglove, use_sim_time=args.clock is not None,
                                  extra_args=("--log-level", "warn"))  # its errors only: the line below says where
            print(connect_line(*args.foxglove), flush=True)
        return exec_player(args)
    except CliError as error:  # the player executable is not installed
        raise LookupError(str(error)) from None
