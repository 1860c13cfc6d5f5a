"""The `inprocess` engine: composed runs in this process, one after another, the fast path of studies and sweeps.

A `composed` run (`quartercar simulate --composed`) starts one container process per run, so each run pays the
imports, rclpy's initialisation and DDS discovery again. InProcessRunner pays them once: rclpy is
initialised once in this process, on a ROS domain of its own (leased, like the Runner's), and each run
composes the same nodes the container composes (quartercar_scenario.container.compose) on a fresh
in-process bus, runs the plant to its end, writes the recording and destroys the nodes. The messages
and the recording are the composed run's, bit for bit; the provenance is read from the nodes
themselves instead of through their parameter services. The start/stop protocol's parts are run_protocol's.
"""
from __future__ import annotations

import os
import time

from quartercar_common import contract
from quartercar_scenario import run_protocol
from quartercar_scenario.domain_lease import choose_domain
from quartercar_scenario.provenance import provenance
from quartercar_scenario.run_protocol import PlantEvents, new_run_id, prepare
from quartercar_scenario.run_result import RunError, RunResult
from quartercar_scenario.scenario import Scenario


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

        output, log_dir = prepare(output, log_dir)
        with node_logs.routed(os.path.join(log_dir, "nodes.log"), int(self.node_log_level)):
            return self._run(scenario, output, extra_metadata)

    def _run(self, scenario: Scenario, output: str, extra_metadata: dict | None) -> RunResult:
        run = InProcessRun(self, scenario, output, extra_metadata)
        run_protocol.execute(run, run.phase)
        return run.result


class InProcessRun:
    """One composed run in this process: the run protocol's steps (run_protocol.RunSteps) by direct calls."""

    def __init__(self, runner: InProcessRunner, scenario: Scenario, output: str, extra_metadata: dict | None):
        self.runner, self.scenario, self.output, self.extra_metadata = runner, scenario, output, extra_metadata
        self.started = time.monotonic()
        self.result = RunResult(scenario, output, runner.domain_id)
        self.events = PlantEvents(new_run_id())
        self.created = []

    def phase(self, name: str) -> None:
        self.result.phase_s[name] = time.monotonic() - self.started

    def start_nodes(self) -> None:
        """The run's nodes, composed; the plant starts itself (nobody else will start it), and each of its events
        is also heard here, as a separate orchestrator hears them."""
        import rclpy.logging

        from quartercar_common import intra_process
        from quartercar_common.node_support import StartupError, check_params_files
        from quartercar_scenario.container import compose

        intra_process.disable()  # a fresh bus: nothing of the last run's nodes is left on it
        self.specs = self.scenario.nodes(run_id=self.events.run_id, autostart=True)
        nodes = [{"package": s.package, "executable": s.executable, "name": s.name, "ros_args": s.ros_args()}
                 for s in [self.scenario.recorder(self.output, sim_clock=False), *self.specs]]
        # By logger name, before the nodes exist (a node's own `--log-level` is read only at rclpy.init, which this
        # process did once, or its user did): info at least, for the log file; node_logs shows what was asked.
        level = min(self.runner.node_log_level, rclpy.logging.LoggingSeverity.INFO)
        for spec in nodes:
            rclpy.logging.set_logger_level(spec["name"], level)
        try:
            for spec in nodes:
                check_params_files([spec["name"], *spec["ros_args"]])
            self.plant, self.recorder, self.created = compose(nodes)
        except (StartupError, ValueError) as error:
            raise RunError(str(error)) from None
        publish_event, events = self.plant.event, self.events

        def event(name: str, **fields) -> None:  # what a separate orchestrator hears on contract.PLANT_EVENTS
            events.add(name, **fields)
            publish_event(name, **fields)
        self.plant.event = event

    def send_provenance(self) -> dict:
        """The provenance, with every node's parameters read from the node itself, handed to the recorder."""
        by_name = {node.get_name(): node for node in self.created}
        parameters = {spec.name: _parameters(by_name[spec.name]) for spec in self.specs}
        records = provenance(self.scenario, parameters, self.runner.domain_id, self.extra_metadata)
        self.recorder.add_metadata(records)
        return records

    def until_recorder_ready(self, records: dict) -> None:
        # The loop topics are direct calls here; the events go through DDS even so (they are latched, not loop
        # topics): the recorder's reader must be matched before the run, or a short run ends before it ever is.
        _wait(self.plant, lambda: self.plant.events_pub.get_subscription_count() > 0,
              f"the recorder to match {contract.PLANT_EVENTS}")

    def run_plant(self) -> None:
        from quartercar_common.node_support import StartupError

        try:
            self.plant.run()
        except StartupError as error:
            raise RunError(f"plant: {error}") from None
        self.events.finish(self.result)

    def until_recorded(self, records: dict) -> None:
        recorder, events = self.recorder, self.events

        def every_event_recorded() -> bool:
            recorder.drain()
            return recorder.writer.message_counts.get(contract.PLANT_EVENTS, 0) >= len(events.events)
        _wait(self.plant, every_event_recorded, "the recorder to receive every event")
        recorder.drain_until_quiet()

    def end_run(self) -> None:
        self.result.recorder_counts = dict(self.recorder.writer.message_counts)
        self.recorder.finish()

    def stop(self) -> None:
        from quartercar_common import intra_process

        for node in reversed(self.created):
            node.destroy_node()
        intra_process.disable()


def _wait(plant, predicate, what: str, timeout: float = 10.0) -> None:
    """Serve the nodes (the plant's executor has them all) until predicate() or timeout."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise RunError(f"timed out after {timeout:g} s waiting for {what}")
        plant.executor_.spin_once(timeout_sec=0.01)


def _parameters(node) -> dict:
    """A node's parameters as its parameter services report them (names and values)."""
    names = sorted(node.list_parameters([], 0).names)
    return {name: node.get_parameter(name).value for name in names}
