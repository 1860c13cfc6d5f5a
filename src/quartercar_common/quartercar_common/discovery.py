"""Discovery defaults for every quartercar process, applied to the environment before rclpy.init.

No rclpy import: the orchestrator (`quartercar simulate`, the tests) applies them to itself and to the
environment of the nodes it starts before any ROS participant exists."""
from __future__ import annotations

import os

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
