"""QoS from the command line (ros2cli's --qos-* options), and the profile a subscription should use."""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSPresetProfiles, QoSProfile, ReliabilityPolicy

from quartercar_ros2cli.api.node import CliNode

QOS_PROFILES = ["unknown", "system_default", "sensor_data", "services_default", "parameters",
                "parameter_events", "action_status_default", "best_available"]
QOS_HISTORY = ["system_default", "keep_last", "keep_all", "unknown"]
QOS_RELIABILITY = ["system_default", "reliable", "best_effort", "unknown", "best_available"]
QOS_DURABILITY = ["system_default", "transient_local", "volatile", "unknown", "best_available"]


def add_qos_arguments(parser, subscribe: bool, default_preset: str | None) -> None:
    """ros2topic's --qos-profile/-depth/-history/-reliability/-durability options."""
    what = "subscribe with" if subscribe else "publish with"
    parser.add_argument("--qos-profile", choices=QOS_PROFILES, default=default_preset,
                        help=f"Quality of service preset profile to {what}"
                             + (f" (default: {default_preset})" if default_preset else
                                " (default: what the publishers offer)"))
    parser.add_argument("--qos-depth", metavar="N", type=int,
                        help=f"Queue size setting to {what} (overrides depth value of --qos-profile option)")
    parser.add_argument("--qos-history", choices=QOS_HISTORY,
                        help=f"History of samples setting to {what} "
                             "(overrides history value of --qos-profile option, default: keep_last)")
    parser.add_argument("--qos-reliability", choices=QOS_RELIABILITY,
                        help=f"Quality of service reliability setting to {what} "
                             "(overrides reliability value of --qos-profile option)")
    parser.add_argument("--qos-durability", choices=QOS_DURABILITY,
                        help=f"Quality of service durability setting to {what} "
                             "(overrides durability value of --qos-profile option)")


def qos_profile(profile: str | None, depth: int | None, history: str | None,
                reliability: str | None, durability: str | None) -> QoSProfile:
    """The preset `profile` (default system_default) with the given policies put over it.

    A system-default history, or keep-last with depth 0, becomes keep-last 10 (the depth
    if one was given), as ros2cli does.
    """
    base = QoSPresetProfiles.get_from_short_key(profile or "system_default")
    qos = QoSProfile(history=base.history, depth=base.depth, reliability=base.reliability,
                     durability=base.durability, lifespan=base.lifespan, deadline=base.deadline,
                     liveliness=base.liveliness,
                     liveliness_lease_duration=base.liveliness_lease_duration)
    if reliability:
        qos.reliability = ReliabilityPolicy.get_from_short_key(reliability)
    if durability:
        qos.durability = DurabilityPolicy.get_from_short_key(durability)
    if history:
        qos.history = HistoryPolicy.get_from_short_key(history)
    if depth is not None:
        qos.depth = depth
    if qos.history == HistoryPolicy.SYSTEM_DEFAULT or (qos.history == HistoryPolicy.KEEP_LAST and qos.depth == 0):
        qos.history, qos.depth = HistoryPolicy.KEEP_LAST, qos.depth or 10
    return qos


def adapts_to_publishers(profile: str | None, reliability: str | None, durability: str | None) -> bool:
    """Whether subscription_qos takes a policy from the publishers (none of the options fixes them all)."""
    return profile is None and (reliability is None or durability is None)


def subscription_qos(cli: CliNode, topic: str, profile=None, depth=None, history=None,
                     reliability=None, durability=None) -> QoSProfile:
    """ros2cli's choice: what the user asked for, else what all publishers offer (those discovered so far:
    graph.wait_for_publishers first).

    RELIABLE only if every publisher is reliable (a reliable reader cannot
    match a best-effort writer), TRANSIENT_LOCAL only if every publisher is.
    """
    qos = qos_profile(profile, depth, history, reliability, durability)
    if not adapts_to_publishers(profile, reliability, durability):
        return qos
    publishers = cli.node.get_publishers_info_by_topic(topic)
    if reliability is None:
        qos.reliability = ReliabilityPolicy.RELIABLE
        if publishers and any(p.qos_profile.reliability != ReliabilityPolicy.RELIABLE for p in publishers):
            qos.reliability = ReliabilityPolicy.BEST_EFFORT
    if durability is None:
        qos.durability = DurabilityPolicy.VOLATILE
        if publishers and all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers):
            qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
    return qos
