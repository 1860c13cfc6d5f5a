"""Integration tests run real node processes: a workspace that is built and sourced, and runners on the
module's own ROS domain (the root conftest.py leases one per module)."""
import os
import shutil

import pytest


def pytest_configure(config):
    if shutil.which("ros2") is None or "AMENT_PREFIX_PATH" not in os.environ:
        raise pytest.UsageError("source ros2_ws/install/setup.sh first (make test does)")


@pytest.fixture
def rclpy_initialised():
    """rclpy initialised in this process for the test, and shut down after, unless it already was."""
    import rclpy
    own = not rclpy.ok()
    if own:
        rclpy.init()
    yield
    if own:
        rclpy.shutdown()


@pytest.fixture(scope="module")
def runner(module_domain):
    from quartercar_scenario.runner import Runner
    r = Runner(log=lambda *_: None)
    yield r
    r.close()


@pytest.fixture(scope="module")
def inprocess_runner(module_domain):
    """Composed runs in this test process: for tests about the loop's numbers, not the process boundary."""
    from quartercar_scenario.inprocess import InProcessRunner
    r = InProcessRunner(domain_id=module_domain, log=lambda *_: None, node_log_level="warn")
    yield r
    r.close()


def _realtime_lock(tmp_path_factory):
    """One realtime run at a time across the test workers: two at SCHED_FIFO at once starve each other's node
    start-up past the runner's 30 s wait. A file lock beside the workers' common temporary directory."""
    import contextlib
    import fcntl

    @contextlib.contextmanager
    def held():
        with open(tmp_path_factory.getbasetemp().parent / "quartercar-realtime.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            yield
    return held()


@pytest.fixture
def realtime_slot(tmp_path_factory):
    with _realtime_lock(tmp_path_factory):
        yield


@pytest.fixture(scope="module")
def realtime_module_slot(tmp_path_factory):
    with _realtime_lock(tmp_path_factory):
        yield

