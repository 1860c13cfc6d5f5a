"""The discovery defaults every quartercar entry point applies before rclpy.init
(quartercar_common.discovery): localhost only, and our Fast DDS profile unless the user has one."""
import os
import re
import subprocess
import sys

import pytest

from quartercar_common.discovery import FASTDDS_PROFILE, discovery_defaults, udp_only_environment, udp_only_profile

# A node with a publisher: the participant's and the writer's default profiles are both used.
CREATE_A_NODE = ("import rclpy; from std_msgs.msg import Float64; rclpy.init(); "
                 "node = rclpy.create_node('profile_check'); "
                 "node.create_publisher(Float64, '/profile_check', 10); node.destroy_node(); rclpy.shutdown()")


def test_defaults_on_a_bare_environment():
    environ = {}
    discovery_defaults(environ)
    assert environ == {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "FASTRTPS_DEFAULT_PROFILES_FILE": FASTDDS_PROFILE}


@pytest.mark.parametrize("user", [
    {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"},
    {"FASTRTPS_DEFAULT_PROFILES_FILE": "/home/me/fastdds.xml"},
    {"FASTDDS_DEFAULT_PROFILES_FILE": "/home/me/fastdds.xml"},
])
def test_the_users_own_choice_is_kept(user):
    environ = dict(user)
    discovery_defaults(environ)
    for key, value in user.items():
        assert environ[key] == value
    assert ("FASTRTPS_DEFAULT_PROFILES_FILE" in environ) == ("FASTDDS_DEFAULT_PROFILES_FILE" not in user)


def test_a_profile_in_the_working_directory_is_kept(tmp_path, monkeypatch):
    (tmp_path / "DEFAULT_FASTRTPS_PROFILES.xml").write_text("<dds/>")
    monkeypatch.chdir(tmp_path)
    environ = {}
    discovery_defaults(environ)
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" not in environ


def test_another_rmw_gets_no_fast_dds_profile():
    environ = {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}
    discovery_defaults(environ)
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" not in environ


def _node_output(profile: str) -> str:
    env = {**os.environ, "FASTRTPS_DEFAULT_PROFILES_FILE": profile}
    done = subprocess.run([sys.executable, "-c", CREATE_A_NODE], env=env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    return re.sub(r"\x1b\[[0-9;]*m", "", done.stdout + done.stderr)  # Fast DDS colours its log


def test_fast_dds_loads_the_shipped_profile_without_an_error(tmp_path):
    assert os.path.isfile(FASTDDS_PROFILE)
    assert "XMLPARSER" not in _node_output(FASTDDS_PROFILE)
    # The check can fail: Fast DDS reports a profile it cannot parse on stderr and carries on with its defaults.
    shipped = open(FASTDDS_PROFILE, encoding="utf-8").read()
    for part in ("leaseAnnouncement", "heartbeatPeriod"):  # the participant's change, the writer's change
        broken = tmp_path / f"broken_{part}.xml"
        start = shipped.index(f"<{part}>")
        broken.write_text(shipped[:start] + shipped[start:].replace("<sec>0</sec>", "<sec>zero</sec>", 1))
        assert "[XMLPARSER Error]" in _node_output(str(broken)), part


def test_the_udp_only_profile_keeps_ours_with_one_udp_transport(tmp_path):
    import xml.etree.ElementTree as ET

    ns = {"d": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    root = ET.parse(udp_only_profile(str(tmp_path / "udp.xml"), loopback=True)).getroot()
    (descriptor,) = root.findall("d:profiles/d:transport_descriptors/d:transport_descriptor", ns)
    assert descriptor.findtext("d:type", namespaces=ns) == "UDPv4"
    assert [a.text for a in descriptor.findall("d:interfaceWhiteList/d:address", ns)] == ["127.0.0.1"]
    rtps = root.find("d:profiles/d:participant/d:rtps", ns)
    assert rtps.findtext("d:userTransports/d:transport_id", namespaces=ns) == descriptor.findtext(
        "d:transport_id", namespaces=ns)
    assert rtps.findtext("d:useBuiltinTransports", namespaces=ns) == "false"
    assert rtps.find("d:builtin/d:discovery_config/d:leaseAnnouncement", ns) is not None  # ours, kept
    assert root.find("d:profiles/d:data_writer/d:times/d:heartbeatPeriod", ns) is not None
    assert "XMLPARSER" not in _node_output(str(tmp_path / "udp.xml"))
    anywhere = ET.parse(udp_only_profile(str(tmp_path / "any.xml"), loopback=False)).getroot()
    assert anywhere.find(".//d:interfaceWhiteList", ns) is None


@pytest.mark.parametrize("reach, loopback", [("LOCALHOST", True), ("SUBNET", False)])
def test_a_udp_only_process_keeps_the_runs_reach(tmp_path, reach, loopback):
    environ = {"ROS_AUTOMATIC_DISCOVERY_RANGE": reach, "FASTRTPS_DEFAULT_PROFILES_FILE": FASTDDS_PROFILE}
    out = udp_only_environment(environ, str(tmp_path))
    # rmw_fastrtps replaces the transports of a LOCALHOST participant: SUBNET with UDP on 127.0.0.1 instead.
    assert out["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    assert ("127.0.0.1" in open(out["FASTRTPS_DEFAULT_PROFILES_FILE"]).read()) == loopback
    assert environ["FASTRTPS_DEFAULT_PROFILES_FILE"] == FASTDDS_PROFILE   # the run's own is untouched


@pytest.mark.parametrize("user", [
    {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "FASTRTPS_DEFAULT_PROFILES_FILE": "/home/me/fastdds.xml"},
    {"ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF", "FASTRTPS_DEFAULT_PROFILES_FILE": FASTDDS_PROFILE},
])
def test_a_users_own_transport_choice_is_kept(tmp_path, user):
    assert udp_only_environment(user, str(tmp_path)) == user
