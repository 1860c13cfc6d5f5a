"""Two "hosts" (network namespaces joined by a veth pair): plant and road on one, the controller on the other.

With the project's default (discovery on localhost only) they never see each other, so one user's
run cannot drive another user's plant on the same LAN; with ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET,
as the README describes for spreading nodes over machines, the loop closes over the veth link.
Needs root and iproute2 (`ip netns`); skipped with the reason otherwise.
"""
import os
import shutil
import subprocess
import uuid

import pytest

from quartercar_scenario.executables import find_executable

SUBNET = "10.213.{}.0/24"


def _ip(*args, check=True):
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check, timeout=10)


@pytest.fixture(scope="module")
def two_hosts():
    if os.geteuid() != 0 or shutil.which("ip") is None:
        pytest.skip("needs root and iproute2 for network namespaces")
    tag = uuid.uuid4().hex[:6]
    hosts = (f"qc_plant_{tag}", f"qc_ctrl_{tag}")
    links = (f"qcp{tag}", f"qcc{tag}")
    octet = int(tag[:2], 16)
    try:
        for ns in hosts:
            _ip("netns", "add", ns)
        _ip("link", "add", links[0], "type", "veth", "peer", "name", links[1])
        for index, (ns, link) in enumerate(zip(hosts, links), start=1):
            _ip("link", "set", link, "netns", ns)
            _ip("-n", ns, "addr", "add", SUBNET.format(octet).replace(".0/", f".{index}/"), "dev", link)
            _ip("-n", ns, "link", "set", "lo", "up")
            _ip("-n", ns, "link", "set", link, "up")
            _ip("-n", ns, "route", "add", "224.0.0.0/4", "dev", link)  # DDS discovery is multicast on a subnet
    except subprocess.CalledProcessError as error:
        for ns in hosts:
            _ip("netns", "del", ns, check=False)
        pytest.skip(f"network namespaces unavailable here: {error.stderr.strip()}")
    yield hosts, links
    for ns in hosts:
        _ip("netns", "del", ns, check=False)


def _bytes_sent(ns: str, link: str) -> int:
    """Transmit byte counter of `link` inside namespace `ns` (/proc/net/dev, 9th number)."""
    dev = subprocess.run(["ip", "netns", "exec", ns, "cat", "/proc/net/dev"], capture_output=True, text=True,
                         check=True, timeout=10).stdout
    for line in dev.splitlines():
        if line.strip().startswith(f"{link}:"):
            return int(line.split(":", 1)[1].split()[8])
    raise AssertionError(f"{link} not found in {ns}")


def _close_loop(hosts, environ, startup_timeout_s: float) -> subprocess.CompletedProcess:
    """Road and plant on the first host, a P controller on the second; returns the plant's run."""
    plant_host, controller_host = hosts
    sim = ["-p", "use_sim_time:=true"]
    peers = [
        subprocess.Popen(["ip", "netns", "exec", controller_host, find_executable("quartercar_controller",
                          "pid_controller"), "--ros-args", *sim, "-p", "ki:=0.0", "-p", "kd:=0.0"], env=environ,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL),
        subprocess.Popen(["ip", "netns", "exec", plant_host, find_executable("road_profile", "road_node"),
                          "--ros-args", *sim], env=environ, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL),
    ]
    try:
        return subprocess.run(["ip", "netns", "exec", plant_host, find_executable("quartercar_plant", "plant_node"),
                               "--ros-args", "-p", "duration:=1.0", "-p", "autostart:=true",
                               "-p", f"startup_timeout:={startup_timeout_s}", "-p", "min_state_subscribers:=1"],
                              env=environ, capture_output=True, text=True, timeout=60)
    finally:
        for peer in peers:
            peer.terminate()
        for peer in peers:
            peer.wait(10)


def test_by_default_the_two_hosts_do_not_see_each_other(two_hosts):
    hosts, _ = two_hosts
    environ = {k: v for k, v in os.environ.items() if k != "ROS_AUTOMATIC_DISCOVERY_RANGE"}  # the nodes' default
    # A peer that discovery can reach connects well within this; the controller on the other host never does.
    run = _close_loop(hosts, environ, startup_timeout_s=3.0)
    assert run.returncode == 2
    assert "no controller and road connected within startup_timeout" in run.stderr


def test_with_subnet_discovery_the_loop_closes_over_the_link(two_hosts):
    hosts, links = two_hosts
    # UDP only: shared memory would carry the data between namespaces of one kernel, not the link.
    environ = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}
    before = _bytes_sent(hosts[0], links[0])
    run = _close_loop(hosts, environ, startup_timeout_s=8.0)
    assert run.returncode == 0, run.stderr[-500:]
    assert '"steps": 1000' in run.stderr + run.stdout
    # 1000 states of > 100 bytes each left the plant's host over the veth link.
    assert _bytes_sent(hosts[0], links[0]) - before > 100_000
