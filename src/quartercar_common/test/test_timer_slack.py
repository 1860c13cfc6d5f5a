"""The timer slack of a realtime wait (the plant's loop, the player): set on the calling thread only, read back
from the kernel."""
import ctypes
import threading

import pytest

pytest.importorskip("rclpy")

from quartercar_common.node_support import REALTIME_TIMER_SLACK_NS, set_timer_slack

PR_SET_TIMERSLACK, PR_GET_TIMERSLACK = 29, 30
OWN_SLACK_NS = 50_000  # the kernel's default: what this thread keeps, whatever an earlier test of the worker set


def test_the_slack_is_the_calling_threads_own():
    libc = ctypes.CDLL(None)
    before = libc.prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0)
    assert libc.prctl(PR_SET_TIMERSLACK, OWN_SLACK_NS, 0, 0, 0) == 0
    seen = {}

    def in_a_thread():
        seen["set"] = set_timer_slack(REALTIME_TIMER_SLACK_NS)
        seen["slack"] = libc.prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0)
    thread = threading.Thread(target=in_a_thread)
    thread.start()
    thread.join()
    assert seen == {"set": True, "slack": 1000}
    try:
        assert libc.prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0) == OWN_SLACK_NS  # this thread kept its own
    finally:
        libc.prctl(PR_SET_TIMERSLACK, before, 0, 0, 0)
