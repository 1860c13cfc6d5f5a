"""Settings for every test of the repository (tests/ and src/*/test)."""
import os
import shutil
import signal
import subprocess

import pytest

# The slowest modules, slowest first (the sum of their tests' wall times in a `make test` run). `make test` hands out
# whole modules (--dist loadfile) in collection order (--no-loadscope-reorder): started first, they do not end the
# run on one worker while the other has nothing left to do.
SLOWEST_FIRST = (
    "tests/test_chaos.py",
    "tests/test_failures.py",
    "tests/test_degraded.py",
    "tests/test_run_isolation.py",
    "src/quartercar_ros2cli/test/test_ros2cli_behaviour.py",
    "src/quartercar_ros2cli/test/test_ros2_cli.py",
    "src/quartercar_ros2cli/test/test_ros2_bag.py",
    "src/quartercar_recording/test/test_hostile_files.py",
    "tests/test_closed_loop.py",
    "tests/test_parameters_in_force.py",
    "tests/test_engines.py",
    "tests/test_python_api.py",
    "tests/test_foxglove_live.py",
    "tests/test_swap.py",
    "tests/test_sweep.py",
    "tests/test_registries.py",
    "src/quartercar_analysis/test/test_loop.py",
    "tests/test_cli.py",
    "tests/test_composed.py",
    "src/quartercar_scenario/test/test_study_runs.py",
    "tests/test_user_inputs.py",
    "src/quartercar_scenario/test/test_study_page.py",
    "tests/test_mpc.py",
    "tests/test_controller_registry.py",
    "tests/test_realtime_metrics.py",
    "tests/test_user_controller.py",
    "tests/test_study_pool.py",
    "src/quartercar_recording/test/test_recorder_node.py",
    "tests/test_batched.py",
    "tests/test_quiet_output.py",
    "tests/test_controllers.py",
    "tests/test_node_startup.py",
    "tests/test_batched_sweep.py",
    "src/quartercar_recording/test/test_full_disk.py",
    "tests/test_isolation.py",
    "src/quartercar_foxglove/test/test_bridge_node.py",
    "tests/test_robot_description.py",
    "tests/test_mpc_node.py",
    "tests/test_mpc_vehicle.py",
    "tests/test_interrupt.py",
    "examples/user_controller/test_body_spring_controller.py",
    "src/road_profile/test/test_iso8608.py",
    "tests/test_handshake.py",
    "tests/test_manual_run.py",
    "src/quartercar_scenario/test/test_tune.py",
    "tests/test_corner_models.py",
)

_session_lease = None  # held for the whole session: no other session on this host takes its domain
_used_domains: set[int] = set()


def _lease(exclude=()):
    from quartercar_scenario.runner import choose_domain
    return choose_domain({k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}, exclude=exclude)


def pytest_configure(config):
    global _session_lease
    try:
        from quartercar_common.discovery import discovery_defaults
    except ImportError:  # not sourced: tests/conftest.py says so
        return
    # A free domain for the session (and for what runs outside a module), localhost-only discovery.
    domain, _, _session_lease = _lease()
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    discovery_defaults()  # as every quartercar entry point: this process's participants and the nodes it starts
    # Started in the background by a non-interactive shell, pytest inherits SIGINT ignored, and so would
    # every node and `ros2` command a test starts: the tests that press Ctrl-C need it delivered.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    # Fast DDS keeps each shared-memory port, with its settings, in /dev/shm, and a new participant reuses a
    # port that a dead one left, and ports left by runs with another profile break later tests.
    # Fast DDS's own cleaner removes those whose lock file no live process holds (not every one).
    fastdds = shutil.which("fastdds")
    if fastdds:
        subprocess.run([fastdds, "shm", "clean"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                       timeout=60, check=False)


def pytest_collection_modifyitems(config, items):
    """SLOWEST_FIRST's modules first; the order of the others, and of the tests in each module, unchanged."""
    rank = {path: i for i, path in enumerate(SLOWEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.nodeid.split("::")[0], len(rank)))


@pytest.fixture(scope="module", autouse=True)
def module_domain():
    """A fresh free ROS domain per test module, leased (a file lock) so that no other test session or
    worker on this host takes it: endpoints of processes a test SIGKILLed linger in DDS discovery for a
    while, and must not reach the next module's nodes. Tests read it from $ROS_DOMAIN_ID when they need it."""
    domain, _, lease = _lease(exclude=_used_domains)
    _used_domains.add(domain)
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    yield domain
    lease.release()
