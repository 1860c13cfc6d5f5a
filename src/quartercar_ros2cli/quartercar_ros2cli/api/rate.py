"""`topic hz`'s rate of arrivals over a window of messages."""
from __future__ import annotations

import math


class RateMeter:
    """Inter-arrival times of the last `window` messages; a report at most once a second."""

    def __init__(self, window: int):
        self.window = window
        self.deltas: list[int] = []
        self.last = None
        self.last_printed = None

    def add(self, now_ns: int) -> bool:
        """Count a message received at now_ns; True when time went back and the counters were reset."""
        if now_ns == 0:  # ROS time not yet received (use_sim_time)
            return False
        if self.last is None or now_ns < self.last:  # first message, or time jumped back
            reset = self.last is not None and bool(self.deltas)
            self.last, self.deltas = now_ns, []
            return reset
        self.deltas.append(now_ns - self.last)
        self.last = now_ns
        if len(self.deltas) > self.window:
            del self.deltas[0]
        return False

    def report(self) -> str | None:
        """ros2topic's report once a second of message time has passed since the last one, else None."""
        if not self.deltas:
            return None
        if self.last_printed is None:
            self.last_printed = self.last
            return None
        if self.last < self.last_printed + 1_000_000_000:
            return None
        self.last_printed = self.last
        n = len(self.deltas)
        mean = sum(self.deltas) / n
        rate = 1e9 / mean if mean > 0 else 0.0
        std = math.sqrt(sum((d - mean) ** 2 for d in self.deltas) / n)
        return (f"average rate: {rate:.3f}\n\tmin: {min(self.deltas) * 1e-9:.3f}s "
                f"max: {max(self.deltas) * 1e-9:.3f}s std dev: {std * 1e-9:.5f}s window: {n}")

