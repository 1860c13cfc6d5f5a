"""`ros2 bag play BAG`, with ros2bag's arguments, for MCAP: runs the player node in place of this process."""
from __future__ import annotations

from quartercar_ros2cli.api import bag

HELP = "Play back ROS data from a bag"
DESCRIPTION = "Play back ROS data from a bag (MCAP)"


def add_arguments(parser) -> None:
    bag.add_play_arguments(parser, ros2bag=True)
    bag.add_storage_argument(parser)


def main(args) -> int:
    bag.check_storage(args.storage)
    return bag.exec_player(args)
