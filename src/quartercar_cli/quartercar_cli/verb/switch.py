"""quartercar switch NODE: make NODE the active controller of the running plant, at the next step.

The same as `ros2 param set /plant active_controller NODE`.
"""
from __future__ import annotations

import rclpy
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from quartercar_common.discovery import discovery_defaults


def add_arguments(parser) -> None:
    parser.add_argument("node", help="controller node name, e.g. pid2 or passive_controller")
    parser.add_argument("--plant", default="plant", help="the plant node's name (default: plant)")
    parser.add_argument("--timeout", type=float, default=5.0, help="seconds to wait for the plant (default: 5)")


def run(args) -> int:
    discovery_defaults()
    rclpy.init()
    node = rclpy.create_node("quartercar_switch")
    try:
        client = AsyncParameterClient(node, args.plant)
        if not client.wait_for_services(timeout_sec=args.timeout):
            raise RuntimeError(f"no plant node '/{args.plant}' in ROS domain (check ROS_DOMAIN_ID)")
        future = client.set_parameters([Parameter("active_controller", value=args.node.lstrip("/"))])
        rclpy.spin_until_future_complete(node, future, timeout_sec=args.timeout)
        if not future.done():
            raise RuntimeError(f"/{args.plant} did not answer within {args.timeout} s")
        result = future.result().results[0]
        if not result.successful:
            raise ValueError(f"switch refused: {result.reason}")
        print(f"/{args.plant}: active controller -> {args.node.lstrip('/')} (at the next step)")
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
