"""Switch the running plant's active controller, as `ros2 param set /plant active_controller NODE` does."""
from __future__ import annotations

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from quartercar_common.discovery import discovery_defaults


def switch_controller(controller: str, plant: str = "plant", timeout_s: float = 5.0) -> str:
    """Make a controller node the plant's active controller; the plant switches at its next step.

    Runs on a context of its own, so a process that already uses rclpy can call it too.

    Parameters
    ----------
    controller : str
        The controller node's name, e.g. pid2 (a leading "/" is dropped).
    plant : str
        The plant node's name.
    timeout_s : float
        Seconds to wait for the plant's parameter services, and then again for its answer.

    Returns
    -------
    str
        The name the plant's active_controller was set to.

    Raises
    ------
    RuntimeError
        No such plant node in the ROS domain, or no answer in time.
    ValueError
        The plant refused the switch; the message holds its reason.
    """
    name = controller.lstrip("/")
    discovery_defaults()
    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    executor = SingleThreadedExecutor(context=context)
    node = rclpy.create_node("quartercar_switch", context=context)
    try:
        executor.add_node(node)
        client = AsyncParameterClient(node, plant)
        if not client.wait_for_services(timeout_sec=timeout_s):
            raise RuntimeError(f"no plant node '/{plant}' in ROS domain (check ROS_DOMAIN_ID)")
        future = client.set_parameters([Parameter("active_controller", value=name)])
        executor.spin_until_future_complete(future, timeout_sec=timeout_s)
        if not future.done():
            raise RuntimeError(f"/{plant} did not answer within {timeout_s} s")
        result = future.result().results[0]
        if not result.successful:
            raise ValueError(f"switch refused: {result.reason}")
        return name
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
