"""The command's own node: a hidden rclpy node with its own context and executor."""
from __future__ import annotations

import os
import time
from collections.abc import Callable

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from quartercar_common.discovery import discovery_defaults
from quartercar_ros2cli.api import CliError

HIDDEN_PREFIX = "_"
POLL = 0.05  # s between checks of a condition while spinning


class CliNode:
    """A hidden node plus an executor, for one command; use as a context manager.

    rclpy's default signal handling is kept: Ctrl-C raises KeyboardInterrupt
    out of spin_once, which the verb wrapper turns into a quiet exit.
    """

    def __init__(self, node_name: str | None = None, use_sim_time: bool = False):
        self.context = rclpy.Context()
        discovery_defaults()  # as the nodes: localhost only, announced every 0.5 s
        rclpy.init(args=[], context=self.context)
        name = node_name or f"{HIDDEN_PREFIX}ros2cli_{os.getpid()}"
        try:
            self.node = rclpy.create_node(name, context=self.context, start_parameter_services=False)
        except Exception as error:  # invalid --node-name
            rclpy.try_shutdown(context=self.context)
            raise CliError(f"Invalid node name '{name}': {str(error).splitlines()[0]}") from None
        if use_sim_time:
            self.node.set_parameters([Parameter("use_sim_time", value=True)])
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.started = time.monotonic()

    def __enter__(self) -> CliNode:
        return self

    def __exit__(self, *_exc) -> None:
        try:
            self.executor.shutdown(timeout_sec=0.1)
            self.node.destroy_node()
        finally:
            rclpy.try_shutdown(context=self.context)

    def ok(self) -> bool:
        return self.context.ok()

    def spin_once(self, timeout: float = 0.1) -> None:
        self.executor.spin_once(timeout_sec=timeout)

    def spin_for(self, duration: float) -> None:
        end = time.monotonic() + duration
        while self.ok() and (left := end - time.monotonic()) > 0:
            self.spin_once(min(left, 0.1))

    def spin_until(self, done: Callable[[], bool], timeout: float | None = None) -> bool:
        """Spin until done() or the timeout (None: forever); return done()."""
        end = None if timeout is None else time.monotonic() + timeout
        while self.ok() and not done():
            if end is not None and time.monotonic() >= end:
                break
            self.spin_once(POLL if end is None else max(0.0, min(POLL, end - time.monotonic())))
        return done()

    def spin_until_future(self, future, timeout: float | None = None):
        """The future's result once done; CliError on a timeout or the call's exception."""
        self.spin_until(future.done, timeout)
        if not future.done():
            raise CliError("Timed out waiting for the service response")
        if future.exception() is not None:
            raise CliError(f"Exception while calling service: {future.exception()}")
        return future.result()
