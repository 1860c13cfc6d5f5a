"""The timer slack of a realtime wait (the plant's loop, the player): set on the calling thread only, read back
from the kernel."""
import ctypes
import threading

import pytest

pytest.importorskip("rclpy")

from quartercar_common.node_support import REALTIME_TIMER_SLACK_NS, set_timer_slack

PR_GET_TIMERSLACK = 30


def test_the_slack_is_the_calling_threads_own():
    libc = ctypes.CDLL(None)
    before = libc.prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0)
    seen = {}

    def in_a_thread():
        seen["set"] = set_timer_slack(REALTIME_TIMER_SLACK_NS)
        seen["slack"] = libc.prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0)
    thread = threading.Thread(target=in_a_thread)
    thread.start()
    thread.join()
    assert seen == {"set": True, "slack": 1000}
    assert libc.prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0) == before != 1000  # this thread kept its own
