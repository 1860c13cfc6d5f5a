"""The plant's URDF for robot_state_publisher: from parameters (no ROS), from the running plant's latched
/robot_description, and as the params file robot_state_publisher reads it from (its `robot_description` parameter;
it does not subscribe to the topic)."""
from __future__ import annotations

import time

import yaml

from quartercar_common import contract
from quartercar_common.discovery import discovery_defaults
from quartercar_plant.description import plant_robot_description  # noqa: F401 (the offline one, re-exported)

# The latched history (a URDF per parameter change) can arrive in more than one delivery: after the first sample,
# the newest is the one held once nothing new has come for this long (over two of our writers' heartbeat periods,
# after which a sample still missing is resent).
HISTORY_QUIET_S = 0.25


class _BlockDumper(yaml.SafeDumper):
    """Multi-line strings as literal blocks (|): the URDF stays readable in the file."""


_BlockDumper.add_representer(str, lambda dumper, text: dumper.represent_scalar(
    "tag:yaml.org,2002:str", text, style="|" if "\n" in text else None))


def state_publisher_params(urdf: str) -> str:
    """A ROS params file (YAML) giving any node (`/**`) the parameter robot_description = urdf."""
    return yaml.dump({"/**": {"ros__parameters": {"robot_description": urdf}}}, Dumper=_BlockDumper,
                     sort_keys=False, width=1 << 16)


def published_description(timeout_s: float = 30.0) -> str:
    """The URDF the running plant publishes on /robot_description (latched: it comes at once if the plant is up).

    Runs on a context of its own, so a process that already uses rclpy can call it too.

    Raises
    ------
    RuntimeError
        Nothing on /robot_description within timeout_s (no plant in this ROS domain).
    """
    import rclpy  # noqa: PLC0415 (the offline description needs no ROS)
    from rclpy.executors import SingleThreadedExecutor  # noqa: PLC0415
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: PLC0415
    from std_msgs.msg import String  # noqa: PLC0415

    discovery_defaults()
    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    executor = SingleThreadedExecutor(context=context)
    node = rclpy.create_node("quartercar_urdf", context=context)
    got: list[str] = []
    try:
        executor.add_node(node)
        # Depth 1: of the plant's latched history only the newest is kept, whatever is still queued.
        newest = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(String, contract.ROBOT_DESCRIPTION, lambda msg: got.append(msg.data), newest)
        deadline = time.monotonic() + timeout_s
        while not got and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=min(0.1, max(0.0, deadline - time.monotonic())))
        if not got:
            raise RuntimeError(f"no URDF on {contract.ROBOT_DESCRIPTION} within {timeout_s:g} s "
                               "(is a plant running in this ROS domain? check ROS_DOMAIN_ID)")
        quiet_until = time.monotonic() + HISTORY_QUIET_S
        while (now := time.monotonic()) < quiet_until:
            count = len(got)
            executor.spin_once(timeout_sec=quiet_until - now)
            if len(got) > count:
                quiet_until = time.monotonic() + HISTORY_QUIET_S
        return got[-1]
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
