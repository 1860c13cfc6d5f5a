"""A composed run: the loop's nodes in ONE process and ONE executor (`quartercar simulate --composed`).

rclpy's counterpart of rclcpp_components' component_container, for this
project's nodes. Each node keeps its name, parameters and services, all on the
plant's EventsExecutor; the loop topics go through
quartercar_common.intra_process (direct calls, no DDS), which is what makes a
composed run many times faster than separate processes (docs/performance.md).

    python -m quartercar_scenario.container COMPOSITION.json

COMPOSITION.json lists the nodes: [{"package", "executable", "name", "ros_args"}, ...],
with `ros_args` as a node would get them from `ros2 run` (`--ros-args -r __node:=... -p ...`).
The container serves until SIGINT/SIGTERM, also after the plant's run ends (like
any component container), then finalizes the recording. Exit codes: 0, 1 if the
recording could not be finalized, 2 for bad input.
"""
from __future__ import annotations

import functools
import importlib
import json
import signal
import sys

# (package, executable) -> the Node class (or factory) its executable runs; each takes rclpy Node options.
# The controller package's executables are its one node (controller_node_class below).
NODE_CLASSES = {
    ("quartercar_plant", "plant_node"): "quartercar_plant.plant_node:PlantNode",
    ("road_profile", "road_node"): "road_profile.road_node:RoadNode",
    ("quartercar_recording", "recorder_node"): "quartercar_recording.recorder_node:RecorderNode",
}
CONTROLLER_PACKAGE, CONTROLLER_NODE = "quartercar_controller", "controller_node"
PROGRAM = "container"


class CompositionError(ValueError):
    """A bad composition file; the message says what."""


def load_composition(path: str) -> list[dict]:
    try:
        with open(path, encoding="utf-8") as stream:
            nodes = json.load(stream)
    except OSError as error:
        raise CompositionError(f"{path}: {error.strerror}") from None
    except ValueError as error:
        raise CompositionError(f"{path}: not JSON ({error})") from None
    if not isinstance(nodes, list) or not nodes:
        raise CompositionError(f"{path}: expected a non-empty list of nodes")
    for index, node in enumerate(nodes):
        if not isinstance(node, dict) or not {"package", "executable", "name", "ros_args"} <= set(node):
            raise CompositionError(f"{path}: node {index} needs package, executable, name and ros_args")
        if (node["package"], node["executable"]) not in NODE_CLASSES and node["package"] != CONTROLLER_PACKAGE:
            raise CompositionError(f"{path}: node {index}: {node['package']}/{node['executable']} cannot be composed; "
                                   f"known: {', '.join('/'.join(k) for k in NODE_CLASSES)} and "
                                   f"{CONTROLLER_PACKAGE}'s executables")
    return nodes


def node_class(package: str, executable: str):
    if package == CONTROLLER_PACKAGE:
        from quartercar_controller.built_in import controller_of_executable
        from quartercar_controller.controller_node import ControllerNode

        # pid_controller, lqr_controller, ...: the node with that controller; controller_node: -p controller:=
        return functools.partial(ControllerNode, controller_of_executable(executable))
    module, _, name = NODE_CLASSES[(package, executable)].partition(":")
    return getattr(importlib.import_module(module), name)


def compose(nodes: list[dict]) -> tuple:
    """Create every node on the in-process bus; returns (plant, recorder or None, all nodes)."""
    from quartercar_common import contract, intra_process
    from quartercar_common.loop_subscriptions import create_clock_subscription
    from quartercar_recording.recorder_node import STATUS_PERIOD_S

    intra_process.enable()
    created, plant, recorder = [], None, None
    for spec in nodes:
        # No node runs on sim time: /clock would then have DDS readers in this process (TimeSource),
        # and every step would pay a DDS publish. Stamps carry sim time regardless.
        args = [*spec["ros_args"], "-p", "use_sim_time:=false"]
        node = node_class(spec["package"], spec["executable"])(cli_args=args)
        created.append(node)
        if spec["executable"] == "plant_node":
            plant = node
        elif spec["executable"] == "recorder_node":
            recorder = node
    if plant is None:
        raise CompositionError("a composition needs the plant")
    if recorder is not None:
        sim_time = {"ns": 0}
        create_clock_subscription(recorder, contract.CLOCK, lambda time_ns: sim_time.update(ns=time_ns), None,
                                  raw=False)
        if plant.loop.mode == "lockstep":
            recorder.log_time_ns = lambda: sim_time["ns"]  # as a separate recorder on use_sim_time logs

        def housekeeping():
            recorder.drain()
            recorder.flush_if_stale()
            recorder.publish_status()
            recorder.poll_graph()
        recorder.create_timer(STATUS_PERIOD_S, housekeeping)
    for node in created:
        if node is not plant:
            plant.executor_.add_node(node)
    return plant, recorder, created


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print(f"usage: python -m quartercar_scenario.{PROGRAM} COMPOSITION.json", file=sys.stderr)
        return 2
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from quartercar_common.discovery import discovery_defaults
    from quartercar_common.node_support import EXIT_BAD_INPUT, StartupError, check_params_files, shutdown

    try:
        nodes = load_composition(argv[0])
        for spec in nodes:
            check_params_files([spec["name"], *spec["ros_args"]])
    except (CompositionError, StartupError) as error:
        print(f"{PROGRAM}: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    signal.signal(signal.SIGINT, shutdown.request)
    signal.signal(signal.SIGTERM, shutdown.request)
    discovery_defaults()
    rclpy.init(args=[PROGRAM], signal_handler_options=SignalHandlerOptions.NO)
    created, recorder, code = [], None, 0
    try:
        plant, recorder, created = compose(nodes)
        plant.run()
        while not shutdown.requested:  # serve (status, parameters) until told to stop
            plant.executor_.spin_once(timeout_sec=0.1)
    except (StartupError, ValueError) as error:
        print(f"{PROGRAM}: error: {error}", file=sys.stderr)
        code = EXIT_BAD_INPUT
    except KeyboardInterrupt:
        pass
    finally:
        if recorder is not None and not recorder.writer.closed:
            try:
                print(recorder.finish(), flush=True)
            except Exception as error:
                print(f"{PROGRAM}: could not finalize {recorder.output}: {error}", file=sys.stderr)
                code = code or 1
        for node in created:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
