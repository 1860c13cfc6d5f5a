"""Composed runs in this process, one after another: the fast path of studies and sweeps.

A `quartercar simulate --composed` run starts one container process per run, so each run pays the
imports, rclpy's initialisation and DDS discovery again. InProcessRunner pays them once: rclpy is
initialised once in this process, on a ROS domain of its own (leased, like the Runner's), and each run
composes the same nodes the container composes (quartercar_scenario.container.compose) on a fresh
in-process bus, runs the plant to its end, writes the recording and destroys the nodes. The messages
and the recording are the composed run's, bit for bit; the provenance is read from the nodes
themselves instead of through their parameter services.
"""
from __future__ import annotations

import os
import time
import uuid

from quartercar_common import contract
from quartercar_scenario.runner import RunError, RunResult, choose_domain, provenance
from quartercar_scenario.scenario import NodeSpec, Scenario

FINAL_EVENTS = ("finished", "diverged", "road_lost")


class InProcessRunner:
    """Runs scenarios composed in this process; run() has the Runner's signature and result."""

    def __init__(self, domain_id: int | None = None, log=print, node_log_level: str = "warn"):
        """node_log_level: the nodes' lines this process's stderr shows (debug, info, warn, error, fatal): by default
        only their warnings and errors (a notebook, a sweep's progress bar); every line goes to the run's log."""
        import rclpy
        import rclpy.logging
        from rclpy.signals import SignalHandlerOptions

        from quartercar_common.discovery import discovery_defaults

        self._lease = None
        if domain_id is None:
            domain_id, how, self._lease = choose_domain(dict(os.environ))
        else:
            how = "given"
        self.domain_id = domain_id
        os.environ["ROS_DOMAIN_ID"] = str(domain_id)
        discovery_defaults()
        log(f"ROS domain {domain_id} ({how}); discovery range {os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']}")
        try:  # rclpy's names and its validator
            self.node_log_level = rclpy.logging.get_logging_severity_from_string(node_log_level)
        except RuntimeError:
            raise ValueError(f"node_log_level must be debug, info, warn, error or fatal, got {node_log_level!r}") \
                from None
        self._rclpy = rclpy
        self._info = rclpy.logging.LoggingSeverity.INFO
        self._owns_rclpy = not rclpy.ok()  # the nodes are made in the default context, as the container's
        if self._owns_rclpy:
            rclpy.init(signal_handler_options=SignalHandlerOptions.NO)

    def close(self) -> None:
        if self._owns_rclpy:
            self._rclpy.try_shutdown()
        if self._lease is not None:
            self._lease.release()
            self._lease = None

    def run(self, scenario: Scenario, output: str, log_dir: str | None = None,
            extra_metadata: dict | None = None) -> RunResult:
        """The nodes' log lines go to LOG_DIR/nodes.log (default: beside the recording, RUN.logs/, as the Runner's
        node processes' do), and those at node_log_level or above to this process's stderr too."""
        from quartercar_scenario import node_logs

        output = os.path.abspath(output)
        log_dir = log_dir or os.path.splitext(output)[0] + ".logs"
        os.makedirs(log_dir, exist_ok=True)
        with node_logs.routed(os.path.join(log_dir, "nodes.log"), int(self.node_log_level)):
            return self._run(scenario, output, extra_metadata)

    def _run(self, scenario: Scenario, output: str, extra_metadata: dict | None) -> RunResult:
        from quartercar_common import intra_process
        from quartercar_common.node_support import StartupError, check_params_files
        from quartercar_scenario.container import compose

        if scenario.kill_controller_at is not None:
            raise RunError("--kill-controller-at needs the nodes in separate processes (not --composed)")
        if scenario.controller_command:
            raise RunError("a --controller-command runs in a process of its own: use the Runner (engine processes)")
        started = time.monotonic()
        output = os.path.abspath(output)
        os.makedirs(os.path.dirname(output), exist_ok=True)
        if os.path.exists(output):
            os.remove(output)
        specs = scenario.nodes()
        run_id = uuid.uuid4().hex
        for spec in specs:
            if spec.name == "plant":
                spec.parameters.update(run_id=run_id, autostart=True)  # nobody else will start it
        loop_topics = contract.loop_topic_types(scenario.corners, scenario.tracks)
        recorder_spec = NodeSpec("quartercar_recording", "recorder_node", "recorder",
                                 {"output": output,
                                  **({} if scenario.model == "quarter" else {"topics": list(loop_topics)})})
        nodes = [{"package": s.package, "executable": s.executable, "name": s.name, "ros_args": s.ros_args()}
                 for s in [recorder_spec, *specs]]
        # By logger name, before the nodes exist (a node's own `--log-level` is read only at rclpy.init, which this
        # process did once, or its user did): info at least, for the log file; node_logs shows what was asked.
        for spec in nodes:
            self._rclpy.logging.set_logger_level(spec["name"], min(self.node_log_level, self._info))
        result = RunResult(scenario, output, self.domain_id)
        events: list[dict] = []
        created = []
        intra_process.disable()  # a fresh bus: nothing of the last run's nodes is left on it
        try:
            try:
                for spec in nodes:
                    check_params_files([spec["name"], *spec["ros_args"]])
                plant, recorder, created = compose(nodes)
            except (StartupError, ValueError) as error:
                raise RunError(str(error)) from None
            result.phase_s["nodes_visible"] = time.monotonic() - started
            by_name = {node.get_name(): node for node in created}
            parameters = {spec.name: _parameters(by_name[spec.name]) for spec in specs}
            recorder.add_metadata(provenance(scenario, parameters, self.domain_id, extra_metadata))
            result.phase_s["recorder_ready"] = time.monotonic() - started
            publish_event = plant.event

            def event(name: str, **fields) -> None:  # what a separate simulate hears on /plant/events
                events.append({"event": name, **fields})
                publish_event(name, **fields)
            plant.event = event
            # The events go through DDS even here (they are latched, not loop topics): the recorder's reader
            # must be matched before the run, or a short run ends before it ever is.
            _wait(plant, lambda: plant.events_pub.get_subscription_count() > 0, "the recorder to match /plant/events")
            try:
                plant.run()
            except StartupError as error:
                raise RunError(f"plant: {error}") from None
            result.phase_s["plant_done"] = time.monotonic() - started

            def every_event_recorded() -> bool:
                recorder.drain()
                return _recorded(recorder, contract.PLANT_EVENTS) >= len(events)
            _wait(plant, every_event_recorded, "the recorder to receive every event")
            recorder.drain_until_quiet()
            final = next((e for e in events if e["event"] in FINAL_EVENTS), None)
            if final is None:
                raise RunError("the plant ended without a final event")
            result.status, result.message = final["event"], final.get("message", "")
            result.plant_summary = next(e for e in reversed(events) if e["event"] == "finished")
            result.recorder_counts = dict(recorder.writer.message_counts)
            recorder.finish()
        finally:
            for node in reversed(created):
                node.destroy_node()
            intra_process.disable()
        result.phase_s["stopped"] = time.monotonic() - started
        return result


def _wait(plant, predicate, what: str, timeout: float = 10.0) -> None:
    """Serve the nodes (the plant's executor has them all) until predicate() or timeout."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise RunError(f"timed out after {timeout:g} s waiting for {what}")
        plant.executor_.spin_once(timeout_sec=0.01)


def _recorded(recorder, topic: str) -> int:
    return int(recorder.writer.message_counts.get(topic, 0))


def _parameters(node) -> dict:
    """A node's parameters as its parameter services report them (names and values)."""
    names = sorted(node.list_parameters([], 0).names)
    return {name: node.get_parameter(name).value for name in names}
