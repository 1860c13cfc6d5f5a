"""Integration tests run real node processes: a workspace that is built and sourced, and runners on the
module's own ROS domain (the root conftest.py leases one per module)."""
import os
import shutil

import pytest


def pytest_configure(config):
    if shutil.which("ros2") is None or "AMENT_PREFIX_PATH" not in os.environ:
        raise pytest.UsageError("source ros2_ws/install/setup.sh first (make test does)")


@pytest.fixture(scope="module")
def runner(module_domain):
    from quartercar_scenario.runner import Runner
    # Normal scheduling in realtime too: a run at SCHED_FIFO starves the start of the other worker's nodes (its
    # import of rclpy then outlasts the 30 s wait for them). The scheduling tests make a Runner of their own.
    r = Runner(log=lambda *_: None, rt_priority=0)
    yield r
    r.close()


@pytest.fixture(scope="module")
def inprocess_runner(module_domain):
    """Composed runs in this test process: for tests about the loop's numbers, not the process boundary."""
    from quartercar_scenario.inprocess import InProcessRunner
    r = InProcessRunner(domain_id=module_domain, log=lambda *_: None, node_log_level="warn")
    yield r
    r.close()
