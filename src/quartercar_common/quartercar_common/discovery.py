"""ROS discovery defaults for every quartercar process, set in the environment before rclpy.init
(no rclpy import here: the orchestrator applies them before it starts ROS)."""
from __future__ import annotations

import os


def localhost_by_default(environ=os.environ) -> None:
    """Discover only on this host unless ROS_AUTOMATIC_DISCOVERY_RANGE says otherwise.

    ROS's own default is SUBNET: a node started on a shared LAN on domain 0 would
    drive, or be driven by, someone else's simulation. Spreading nodes over machines
    is a deliberate choice: export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET (see the README)."""
    if not environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip():
        environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"


FAST_DISCOVERY_PROFILE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "fastdds_discovery.xml")


def fast_discovery_by_default(environ=os.environ) -> None:
    """Announce this participant every 0.5 s instead of Fast DDS's 3 s (fastdds_discovery.xml),
    unless the user has a Fast DDS profile of their own or another RMW.

    Processes started together often miss each other's first announcements, and then see each other
    only at the next periodic one: simulate waited 3.6-4.0 s for its four nodes, 1.1-1.7 s with this.
    Fast DDS 2.x (Jazzy) reads FASTRTPS_DEFAULT_PROFILES_FILE; 3.x reads FASTDDS_DEFAULT_PROFILES_FILE."""
    if environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp") != "rmw_fastrtps_cpp":
        return
    if environ.get("FASTRTPS_DEFAULT_PROFILES_FILE") or environ.get("FASTDDS_DEFAULT_PROFILES_FILE"):
        return
    environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = FAST_DISCOVERY_PROFILE


def discovery_defaults(environ=os.environ) -> None:
    """Both defaults above, before rclpy.init (every quartercar entry point calls this)."""
    localhost_by_default(environ)
    fast_discovery_by_default(environ)
