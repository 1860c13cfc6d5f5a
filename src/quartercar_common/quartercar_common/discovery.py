"""Discovery defaults for every quartercar process, applied to the environment before rclpy.init.

No rclpy import: the orchestrator (`quartercar simulate`, the tests) applies them to itself and to the
environment of the nodes it starts before any ROS participant exists."""
from __future__ import annotations

import os
import xml.etree.ElementTree as ET

FASTDDS_PROFILE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "fastdds_profile.xml")
CWD_PROFILE = "DEFAULT_FASTRTPS_PROFILES.xml"  # Fast DDS 2.x also loads this file from the working directory


def localhost_by_default(environ=os.environ) -> None:
    """Discover only on this host unless ROS_AUTOMATIC_DISCOVERY_RANGE says otherwise.

    ROS's own default is SUBNET: a node started on a shared LAN on domain 0 would
    drive, or be driven by, someone else's simulation. Spreading nodes over machines
    is a deliberate choice: export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET (see the README)."""
    if not environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip():
        environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"


def fastdds_profile_by_default(environ=os.environ) -> None:
    """Use quartercar's Fast DDS profile (fastdds_profile.xml), unless the user has a Fast DDS profile
    of their own or runs another RMW. Fast DDS 2.x (Jazzy) reads FASTRTPS_DEFAULT_PROFILES_FILE.

    - The participant announces itself every 0.5 s instead of 3 s: processes started together otherwise
      often learn of an older one only at its next periodic announcement, seconds later.
    - A reliable writer's heartbeat comes every 0.1 s instead of 3 s: a 1 kHz writer of the loop's depth
      otherwise stalls in publish() whenever its readers acknowledge a heartbeat's worth of samples
      (bench.publish_stalls measures it; docs/performance.md has the figures)."""
    if environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp").strip() not in ("", "rmw_fastrtps_cpp"):
        return
    if environ.get("FASTRTPS_DEFAULT_PROFILES_FILE") or environ.get("FASTDDS_DEFAULT_PROFILES_FILE"):
        return
    if os.path.isfile(CWD_PROFILE):
        return
    environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = FASTDDS_PROFILE


def discovery_defaults(environ=os.environ) -> None:
    """Both defaults above; every quartercar entry point calls this before rclpy.init."""
    localhost_by_default(environ)
    fastdds_profile_by_default(environ)


_NS = "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"


def udp_only_profile(path: str, loopback: bool) -> str:
    """Write quartercar's profile with UDPv4 as the participant's only transport (on 127.0.0.1 alone if
    loopback) to path, and return path.

    For a reader that may be stopped for seconds (the recorder: a debugger, SIGSTOP, a VM pause): a writer
    that found its shared-memory port full while it was stopped can leave it deaf to that writer for the
    rest of the run, and a realtime writer blocks in publish() meanwhile; over UDP the kernel drops what
    does not fit and the reliable protocol resends it (docs/topics-and-timing.md, "Transport limits")."""
    ET.register_namespace("", _NS)
    tree = ET.parse(FASTDDS_PROFILE)
    profiles = tree.getroot().find(f"{{{_NS}}}profiles")
    descriptors = ET.Element(f"{{{_NS}}}transport_descriptors")
    descriptor = ET.SubElement(descriptors, f"{{{_NS}}}transport_descriptor")
    ET.SubElement(descriptor, f"{{{_NS}}}transport_id").text = "quartercar_udp"
    ET.SubElement(descriptor, f"{{{_NS}}}type").text = "UDPv4"
    if loopback:
        ET.SubElement(ET.SubElement(descriptor, f"{{{_NS}}}interfaceWhiteList"), f"{{{_NS}}}address").text = \
            "127.0.0.1"
    profiles.insert(0, descriptors)
    rtps = profiles.find(f"{{{_NS}}}participant/{{{_NS}}}rtps")
    transports = ET.Element(f"{{{_NS}}}userTransports")
    ET.SubElement(transports, f"{{{_NS}}}transport_id").text = "quartercar_udp"
    builtin = ET.Element(f"{{{_NS}}}useBuiltinTransports")
    builtin.text = "false"
    rtps[:0] = [transports, builtin]
    ET.indent(tree, "  ")
    tree.write(path, encoding="UTF-8", xml_declaration=True)
    return path


def udp_only_environment(environ: dict, directory: str) -> dict:
    """The environment of a process that should receive over UDP alone (udp_only_profile), derived from the
    run's: unchanged where the user chose their own Fast DDS profile, another RMW or a discovery range other
    than LOCALHOST and SUBNET. rmw_fastrtps sets its own transports for LOCALHOST, so a LOCALHOST run's
    process gets SUBNET discovery with UDP on 127.0.0.1 only: the same reach, with our transport."""
    reach = environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip().upper()
    if environ.get("FASTRTPS_DEFAULT_PROFILES_FILE") != FASTDDS_PROFILE or reach not in ("LOCALHOST", "SUBNET"):
        return dict(environ)
    loopback = reach == "LOCALHOST"
    path = udp_only_profile(os.path.join(directory, f"fastdds_udp{'_loopback' if loopback else ''}.xml"), loopback)
    return {**environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "FASTRTPS_DEFAULT_PROFILES_FILE": path}
