"""argparse types shared by the ros2 verbs: finite numbers with a lower bound, ros2cli's messages."""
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
