"""Integration tests run real node processes: give the session its own ROS domain,
localhost-only discovery, and a workspace that is built and sourced."""
import os
import shutil

import pytest

from quartercar_common.discovery import discovery_defaults
from quartercar_scenario.runner import choose_domain

_session_lease = None  # held for the whole session: no other session on this host takes its domain


def pytest_configure(config):
    if shutil.which("ros2") is None or "AMENT_PREFIX_PATH" not in os.environ:
        raise pytest.UsageError("source ros2_ws/install/setup.sh first (make test does)")
    if not os.environ.get("QUARTERCAR_TEST_DOMAIN"):
        # A free domain per test session, so parallel sessions never cross-talk.
        global _session_lease
        environ = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
        domain, _, _session_lease = choose_domain(environ)
        os.environ["QUARTERCAR_TEST_DOMAIN"] = str(domain)
    os.environ["ROS_DOMAIN_ID"] = os.environ["QUARTERCAR_TEST_DOMAIN"]
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    discovery_defaults()  # as every quartercar entry point: this process's participants and the nodes it starts


_used_domains: set[int] = set()


@pytest.fixture(scope="module", autouse=True)
def module_domain():
    """A fresh free ROS domain per test module: endpoints of processes a test SIGKILLed linger in DDS
    discovery for a while, and must not reach the next module's nodes."""
    environ = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    domain, _, lease = choose_domain(environ, exclude=_used_domains)
    _used_domains.add(domain)
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    yield domain
    lease.release()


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
