"""When a controller slower than the plant updates; in between its force is held (no ROS imports)."""
from __future__ import annotations

from quartercar_common.settings import SettingSpec

CONTROL_PERIOD = SettingSpec("control_period", float, 0.0, "s", "update the force on this grid and hold it in "
                             "between; 0 = at every state", minimum=0.0, read_only=True)


class ControlSchedule:
    """A controller with period T on a plant stepping at dt updates at the first plant step at or
    after each multiple of T counted from its first state, and holds its force in between (a
    zero-order hold). The grid is absolute, so a T that is not a multiple of dt keeps its mean
    rate without drift. T = 0 updates at every state."""

    def __init__(self, control_period: float = 0.0):
        self.control_period = CONTROL_PERIOD.check(control_period)
        self.period_ns = round(self.control_period * 1e9)
        self._next_ns: int | None = None

    def due(self, time_ns: int) -> bool:
        """True if the controller computes a new force for the state stamped time_ns."""
        if self.period_ns == 0:
            return True
        if self._next_ns is None:
            self._next_ns = time_ns
        if time_ns < self._next_ns:
            return False
        while self._next_ns <= time_ns:
            self._next_ns += self.period_ns
        return True


DEFAULT_CONTROLLER = "pid"
CONTROLLER = SettingSpec("controller", str, DEFAULT_CONTROLLER, "", "registered controller this node runs "
                         "(quartercar controllers lists them)", read_only=True)
CORNER = SettingSpec("corner", str, "", "", "corner of a half or full car to control; '' for the quarter car",
                     read_only=True)
TIME_STEP = SettingSpec("time_step", float, 1e-3, "s", "the plant's time step: the control period unless "
                        "control_period is set", minimum=0.0, exclusive_minimum=True, read_only=True)
WHEELBASE_DELAY = SettingSpec("wheelbase_delay", float, -1.0, "s", "a rear corner's: how much later its wheel "
                              "meets the road its track's preview shows (the plant's wheelbase / vehicle_speed, set "
                              "by the simulator); < 0: not given, the rear corner runs without the preview",
                              read_only=True)
# Declared by the controller node for every controller, besides the controller's own Parameters (one source:
# the node declares them, a Scenario routes --set by them).
HOST_PARAMETERS = (CONTROLLER, CORNER, CONTROL_PERIOD, TIME_STEP, WHEELBASE_DELAY)
