"""argparse types with ros2cli's messages (finite numbers with a lower bound) and ros2cli's discovery options."""
from __future__ import annotations

import argparse
import math


def _bounded(convert, strictly_positive: bool, what: str):
    def parse(text: str):
        try:
            value = convert(text)
        except ValueError:
            value = None
        if value is None or (isinstance(value, float) and not math.isfinite(value)) \
                or (value <= 0 if strictly_positive else value < 0):
            raise argparse.ArgumentTypeError(f"value must be a {what}")
        return value
    parse.__name__ = what.replace(" ", "_").replace("-", "")
    return parse


positive_int = _bounded(int, True, "positive integer")
nonnegative_int = _bounded(int, False, "non-negative integer")
positive_float = _bounded(float, True, "positive number")
nonnegative_float = _bounded(float, False, "non-negative number")


def add_discovery_arguments(parser) -> None:
    """ros2cli's daemon options: accepted for compatibility; discovery is always direct here."""
    parser.add_argument("--spin-time", type=float, default=None, metavar="SPIN_TIME",
                        help="Spin time in seconds to wait for discovery (default: until the "
                             "graph is quiet, 1 to 3 s)")
    parser.add_argument("-s", "--use-sim-time", action="store_true",
                        help="Enable ROS simulation time")
    parser.add_argument("--no-daemon", action="store_true",
                        help="Do not spawn nor use an already running daemon (always the case here)")
