"""Run a scenario as separate node processes, the way a user would with `ros2 run` (composed: one container
process for every node).

Order: recorder, road and controller start first; the plant starts with autostart off and steps only after the
recorder reports a publisher on every recorded topic, so that no message of the run is missed (run_protocol.py).
The long-lived Runner holds the domain, its own ROS node and what is said once; each run's state is a ProcessRun.
Launch and scheduling: processes.py; fault injection: fault_injection.py; provenance: provenance.py.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

from quartercar_common import contract
from quartercar_common.discovery import discovery_defaults, udp_only_environment
from quartercar_scenario import run_protocol
from quartercar_scenario.cpu_layout import available_cpus, cpu_layout, describe
from quartercar_scenario.domain_check import (
    DomainTaken,
    RunIntake,
    RunLock,
    check_before_run,
    guarded_publishers,
    own_gids,
)
from quartercar_scenario.domain_lease import choose_domain
from quartercar_scenario.fault_injection import kill_active_controller_at
from quartercar_scenario.processes import (
    CONTAINER,
    DEFAULT_RT_PRIORITY,
    FOXGLOVE,
    FOXGLOVE_NICE,
    NodeProcess,
    Scheduling,
    foxglove_spec,
    launch,
)
from quartercar_scenario.processes import stop as stop_processes
from quartercar_scenario.provenance import provenance
from quartercar_scenario.run_protocol import PlantEvents, RecorderStatus, new_run_id, prepare
from quartercar_scenario.run_result import RunError, RunResult
from quartercar_scenario.scenario import NodeSpec, Scenario

PLANT_EXIT_S = 10.0  # after its last event and a SIGINT, a plant that has not exited is hung
WRITER_SIDE_SETTLE_S = 0.5  # after the recorder sees every publisher, for the writers to see its readers
REALTIME_QUIET_S = 2.0  # realtime, at the end: the recorder's counts unchanged this long, it has all it will get


class Runner:
    """Runs scenarios one after another on one ROS domain."""

    def __init__(self, domain_id: int | None = None, log=print, environ=None, rt_priority: int | None = None,
                 composed: bool = False, pin_cpus: bool = False, foxglove=None):
        self.composed = composed  # all nodes in one process (quartercar_scenario.container) instead of one each
        # A bridge_core.BridgeOptions: serve the run live to Foxglove, from a bridge node process beside the loop's
        # (docs/foxglove.md)
        self.foxglove = foxglove
        self.pin_cpus = pin_cpus  # each node process on the CPUs cpu_layout gives it
        self.environ = dict(os.environ if environ is None else environ)
        self._lease = None
        self._ports_seen: set[int] | None = None  # the participants on the domain at the last check (domain_check)
        if domain_id is None:
            domain_id, how, self._lease = choose_domain(self.environ)
        else:
            how = "given"
        self.domain_id = domain_id
        self.environ["ROS_DOMAIN_ID"] = str(domain_id)
        # Localhost unless the user chose otherwise: one user's run never drives another's plant.
        discovery_defaults(self.environ)
        # One BLAS thread per node unless the user chose otherwise: the nodes' matrices are a few rows, and OpenBLAS's
        # waiting workers, at SCHED_FIFO in a realtime run, starve every other thread of the machine.
        self.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        self.log = log
        # Realtime runs: None is SCHED_FIFO DEFAULT_RT_PRIORITY where permitted, 0 is normal scheduling.
        self.rt_priority = rt_priority
        self._fifo_refused = False  # said once per Runner
        self.log(f"ROS domain {domain_id} ({how}); discovery range {self.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']}."
                 f" Join from another terminal with: export ROS_DOMAIN_ID={domain_id}")
        # Our own participant, started later by _ros(), discovers as the nodes do.
        for key in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "FASTRTPS_DEFAULT_PROFILES_FILE"):
            if key in self.environ:
                os.environ[key] = self.environ[key]
        self._node = None
        self.current_run: ProcessRun | None = None  # the run under way, or the last one (for callers that watch it)

    @property
    def current(self) -> list[NodeProcess]:
        """The node processes of the run under way, or of the last one."""
        return self.current_run.processes if self.current_run is not None else []

    @property
    def scheduling(self) -> str:
        """What the last realtime run's nodes got."""
        run = self.current_run
        return run.scheduling.name if run is not None and run.scheduling is not None else "SCHED_OTHER"

    # ROS side of the orchestrator --------------------------------------------
    @property
    def node(self):
        return self._ros()

    def _ros(self):
        if self._node is None:
            import rclpy
            from rclpy.signals import SignalHandlerOptions
            from std_msgs.msg import String

            self._owns_rclpy = not rclpy.ok()  # an InProcessRunner in this process may have initialised it
            if self._owns_rclpy:
                rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
            self._rclpy = rclpy
            self._node = rclpy.create_node("quartercar_simulate")
            warn = lambda line: self.log(f"warning: {line}")  # noqa: E731
            # Only the run's plant's events and its recorder's status count once it starts (domain_check.py).
            self._intakes = [RunIntake(self._node, contract.PLANT_EVENTS, self._on_event, warn),
                             RunIntake(self._node, contract.RECORDER_STATUS, self._on_status, warn)]
            self.exit_pub = self._node.create_publisher(String, contract.NODE_EXITED, contract.latched_qos())
            self._own_gids = own_gids([self.exit_pub])  # the domain check's exception
        return self._node

    def _on_status(self, msg) -> None:
        if self.current_run is not None:
            self.current_run.status.take(json.loads(msg.data))

    def _on_event(self, msg) -> None:
        if self.current_run is not None:
            self.current_run.events.take(json.loads(msg.data))

    def close(self) -> None:
        if self._node is not None:
            self._node.destroy_node()
            if self._owns_rclpy:
                self._rclpy.try_shutdown()
            self._node = None
        if self._lease is not None:
            self._lease.release()
            self._lease = None

    def start_intakes(self) -> None:
        """The run starts: from now on only its plant's events and its recorder's status count, and its endpoints
        are left out of this Runner's next domain check (domain_check.py)."""
        for intake in self._intakes:
            intake.start()
        self._own_gids |= guarded_publishers(self._node)

    def spin(self, seconds: float) -> None:
        self._rclpy.spin_once(self._node, timeout_sec=seconds)
        for intake in self._intakes:
            intake.take()

    def node_parameters(self, name: str, timeout: float = 30.0, request_timeout: float = 1.0,
                        check_alive=lambda: None) -> dict:
        """All parameters of a running node, asked through its parameter services.

        The recording's provenance depends on them (metrics read the road's shape from it), so a
        node that does not answer is an error, not an empty record. A request is repeated after
        request_timeout: a service's reader can match before its response writer has matched ours, and
        the answer to a request sent in between is lost (docs/performance.md).
        check_alive raises if a node of the run has exited meanwhile (one that refused its parameters)."""
        from rclpy.parameter import parameter_value_to_python
        from rclpy.parameter_client import AsyncParameterClient

        client = AsyncParameterClient(self._node, name)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            check_alive()
            if not client.wait_for_services(timeout_sec=request_timeout):
                continue
            listed = client.list_parameters()
            self._rclpy.spin_until_future_complete(self._node, listed, timeout_sec=request_timeout)
            if listed.result() is None:
                continue
            names = sorted(listed.result().result.names)
            got = client.get_parameters(names)
            self._rclpy.spin_until_future_complete(self._node, got, timeout_sec=request_timeout)
            if got.result() is not None:
                return {n: parameter_value_to_python(v) for n, v in zip(names, got.result().values)}
        raise RunError(f"node {name} did not report its parameters within {timeout:.0f} s")

    def scheduling_for(self, scenario: Scenario) -> Scheduling | None:
        """A realtime run's scheduling (None: lockstep, normal scheduling, nothing set)."""
        if scenario.mode != "realtime":
            return None
        priority = DEFAULT_RT_PRIORITY if self.rt_priority is None else self.rt_priority
        return Scheduling(0 if self._fifo_refused else priority, self._refused)

    def _refused(self) -> None:
        if not self._fifo_refused:
            self._fifo_refused = True
            self.log("realtime: SCHED_FIFO is not permitted for this user (needs root, CAP_SYS_NICE or an "
                     "rtprio limit in /etc/security/limits.conf); running at normal priority")

    def run(self, scenario: Scenario, output: str, log_dir: str | None = None,
            extra_metadata: dict | None = None, composed: bool | None = None) -> RunResult:
        """Run one scenario, alone on the domain (domain_check.py): refused with a RunError otherwise."""
        lock = RunLock(self.domain_id)
        try:
            lock.acquire()
            self._ports_seen = check_before_run(self.domain_id, self.environ, self._node, self._ros,
                                                lambda: self._own_gids, self._ports_seen)
            for intake in self._intakes:
                intake.open()
        except DomainTaken as error:
            lock.release()
            raise RunError(str(error)) from None
        try:
            self.current_run = ProcessRun(self, scenario, output, log_dir, extra_metadata,
                                          self.composed if composed is None else composed)
            return self.current_run.execute()
        finally:
            lock.release()


class ProcessRun:
    """One run's state and steps on a Runner: its processes, its plant's events, its recorder's status."""

    def __init__(self, runner: Runner, scenario: Scenario, output: str, log_dir: str | None,
                 extra_metadata: dict | None, composed: bool):
        self.runner, self.scenario, self.composed, self.extra_metadata = runner, scenario, composed, extra_metadata
        self.started = time.monotonic()
        self.run_id = new_run_id()
        self.output, self.log_dir = prepare(output, log_dir)
        self.events = PlantEvents(self.run_id)
        self.status = RecorderStatus(self.output)
        self.scheduling = runner.scheduling_for(scenario)
        self.specs = scenario.nodes(run_id=self.run_id)
        self.recorder = scenario.recorder(self.output, stopped_by_engine=True)
        self.loop_topics = contract.loop_topic_types(scenario.corners, scenario.tracks)
        self.processes: list[NodeProcess] = []
        self.result = RunResult(scenario, self.output, runner.domain_id)
        # The recorder receives over UDP alone: a recorder stopped for seconds then records again (discovery.py).
        self.recorder_environ = udp_only_environment(runner.environ, self.log_dir)
        self.cpus: dict[str, frozenset[int]] = {}

    def phase(self, name: str) -> None:
        self.result.phase_s[name] = time.monotonic() - self.started

    def execute(self) -> RunResult:
        from std_msgs.msg import Empty, String

        node = self.runner.node
        # Latched, so per run: a later run's plant must not see this run's start.
        self.start_pub = node.create_publisher(Empty, contract.PLANT_START, contract.latched_qos())
        self.metadata_pub = node.create_publisher(String, contract.RECORDER_METADATA, contract.latched_qos())
        if self.runner.pin_cpus:
            self.cpus = cpu_layout([s.name for s in [self.recorder, *self.specs]], available_cpus())
            self.runner.log(f"CPUs: {describe(self.cpus)}")
        try:
            run_protocol.execute(self, self.phase)
        finally:
            node.destroy_publisher(self.start_pub)
            node.destroy_publisher(self.metadata_pub)
        recorder = self.processes[0] if self.processes else None
        if recorder is not None and recorder.process.returncode not in (0, None):
            raise RunError(f"{recorder.spec.name} exited with code {recorder.process.returncode}: "
                           f"{recorder.last_error()}")
        return self.result

    def end_run(self) -> None:
        self.stop_plant()
        self.result.recorder_counts = dict(self.status.counts)

    def stop(self) -> None:
        stop_processes(list(reversed(self.processes)))

    # processes -------------------------------------------------------------------
    def start(self, spec: NodeSpec, command: list[str] | None = None, nice: int = 0) -> NodeProcess:
        """A node process; nice > 0: an observer at that nice, left out of the realtime scheduling."""
        environ = self.recorder_environ if spec.name == "recorder" else self.runner.environ
        process = launch(spec, self.log_dir, environ, command, self.cpus.get(spec.name), nice)
        if self.scheduling is not None and not nice:
            self.scheduling.schedule(process.process, spec)
        self.processes.append(process)
        return process

    def start_container(self, specs: list[NodeSpec]) -> NodeProcess:
        """One process for every node: quartercar_scenario.container with the nodes' usual arguments."""
        path = os.path.join(self.log_dir, "composition.json")
        with open(path, "w", encoding="utf-8") as stream:
            json.dump([{"package": s.package, "executable": s.executable, "name": s.name, "ros_args": s.ros_args()}
                       for s in specs], stream, indent=1)
        spec = NodeSpec("quartercar_scenario", "container", CONTAINER)
        return self.start(spec, [sys.executable, "-m", "quartercar_scenario.container", path])

    def start_nodes(self) -> None:
        """Every node of the run (the recorder first), the live view's bridge if asked, until all are visible."""
        every = [self.recorder, *self.specs]
        if self.composed:  # the engine refuses a user's command beside a container (engines._refuse_command)
            self.start_container([s for s in every if not s.command])
        for spec in every:
            if spec.command or not self.composed:
                self.start(spec)
        foxglove = self.runner.foxglove
        if foxglove:
            self.start(foxglove_spec(foxglove, self.scenario.mode == "lockstep"), nice=FOXGLOVE_NICE)
        if self.scheduling is not None:
            self.runner.log(f"realtime: the nodes run at {self.scheduling.line(self.composed)}")
        # The bridge too: its server listens once its node is up, so a client can be there from the first step.
        names = [s.name for s in self.specs] + ([FOXGLOVE] if foxglove else [])
        node = self.runner.node
        self.wait(lambda: all(n in node.get_node_names() for n in names), 30,
                  lambda: f"the nodes to start ({self.nodes_missing()})", self.processes)

    def nodes_missing(self) -> str:
        missing = [s for s in self.specs if s.name not in self.runner.node.get_node_names()]
        hints = [f"{s.name} is started as '{' '.join(s.command)} --ros-args -r __node:={s.name} ...': its "
                 "rclpy.init() must take those arguments" for s in missing if s.command]
        return "; ".join([f"not seen: {', '.join(s.name for s in missing)}", *hints])

    def essential(self) -> list[NodeProcess]:
        """Once stepping, the plant handles a dead road or controller itself (stop, hold or fall back, as an event
        in the recording): only the plant and the recorder must stay alive."""
        return [p for p in self.processes if p.spec.name in ("plant", "recorder", CONTAINER)]

    def plant(self) -> NodeProcess | None:
        return next((p for p in self.processes if p.spec.name == "plant"), None)

    # the protocol with the recorder ------------------------------------------------
    def send_provenance(self) -> dict:
        """The provenance, with every node's parameters as its parameter services give them, to the recorder."""
        from std_msgs.msg import String

        check = lambda: self.check_alive(self.processes)  # noqa: E731
        records = provenance(self.scenario, {spec.name: self.runner.node_parameters(spec.name, check_alive=check)
                                             for spec in self.specs}, self.runner.domain_id, self.extra_metadata)
        self.metadata_pub.publish(String(data=json.dumps(records)))
        return records

    def until_recorder_ready(self, records: dict) -> None:
        """Until the recorder sees every topic and the writers' side of those matches has had its moment too
        (discovery is asymmetric: a topic's first samples could miss the recording). The moment counts from
        when the recorder first saw them all: the parameter reads since then count."""
        topics = self.loop_topics
        self.wait(lambda: not self.status.missing(records, topics), 30,
                  lambda: f"the recorder to see every topic ({self.status.missing(records, topics)})", self.processes)
        if self.scheduling is not None and not self.composed:
            self.scheduling.schedule_recorder_threads(self.processes[0])
        seen_at = self.status.all_seen_at(records, topics)
        while time.monotonic() < seen_at + WRITER_SIDE_SETTLE_S:
            self.runner.spin(min(0.05, seen_at + WRITER_SIDE_SETTLE_S - time.monotonic()))

    def run_plant(self) -> None:
        """The plant started, until its final event (a fault injected on the way, if asked); the result's status
        from it."""
        from std_msgs.msg import Empty

        self.runner.start_intakes()
        self.start_pub.publish(Empty())
        budget = max(120.0, 20 * self.scenario.duration)
        if self.scenario.kill_controller_at is not None:
            kill_active_controller_at(self, budget)
        self.wait(lambda: self.events.final() or self.plant_gone(), budget, "the plant to finish", self.essential())
        if not self.events.final():
            raise RunError("the plant exited without its end of run reaching simulate (see its log: "
                           f"{next(p.log_path for p in self.processes if p.spec.name in ('plant', CONTAINER))})")
        # The plant's run is over (a diverged plant exits non-zero on purpose); a container serves on.
        if self.events.summary() is None:
            self.wait(lambda: self.events.summary() is not None, 10, "the plant's summary", self.alive_after_plant())
        self.events.finish(self.result)

    def alive_after_plant(self) -> list[NodeProcess]:
        return [p for p in self.essential() if p.spec.name != "plant"]

    def until_recorded(self, records: dict) -> None:
        """Lockstep loses nothing (the plant waits for the recorder): every count must be reached. Realtime keeps
        its clock instead, so a stalled recorder may have lost messages: once its counts stop growing the run
        ends, and the metrics' recorded_fraction says what is missing."""
        summary = self.result.plant_summary
        received_all = self.status.received_all(self.scenario, summary, records)
        done = received_all if self.scenario.mode == "lockstep" else self.status.quiet_or(received_all,
                                                                                           REALTIME_QUIET_S)
        self.wait(done, 30, lambda: f"the recorder to receive every message (counts so far: {self.status.counts}, "
                  f"{summary['steps']} steps; lost in gaps: "
                  f"{self.status.values.get(contract.STATUS_LOST_MESSAGES)})", self.alive_after_plant())

    def stop_plant(self) -> None:
        """We and the recorder have its last event: end its wait for the acknowledgements (plant_node). A plant
        already past that wait, in Python's exit, dies of the signal instead: clean too."""
        plant = self.plant()
        if plant is None:  # composed: the container is stopped with the others
            return
        clean = {0, 3, 4}  # 3 diverged, 4 road lost: reported as the run's status
        if plant.process.poll() is None:
            plant.process.send_signal(signal.SIGINT)
            clean.add(-signal.SIGINT)
        try:
            code = plant.process.wait(PLANT_EXIT_S)
        except subprocess.TimeoutExpired:
            raise RunError(f"the plant did not exit within {PLANT_EXIT_S:g} s of its last event and a "
                           f"SIGINT: {plant.last_error()}") from None
        if code not in clean:
            raise RunError(f"plant exited with code {code}: {plant.last_error()}")

    def plant_gone(self, grace_s: float = 5.0) -> bool:
        """The plant process ended (code 0) and its last event had grace_s to arrive."""
        plant = self.plant()
        if plant is None or plant.process.poll() is None:
            return False
        plant.exited_at = plant.exited_at or time.monotonic()
        return time.monotonic() - plant.exited_at > grace_s

    # waiting ----------------------------------------------------------------------
    @staticmethod
    def check_alive(processes: list[NodeProcess]) -> None:
        for p in processes:
            code = p.process.poll()
            if code is not None and code != 0:
                raise RunError(f"{p.spec.name} exited with code {code}: {p.last_error()}")

    def announce_exits(self) -> None:
        """Say on NODE_EXITED which node processes of the run have exited: a lockstep plant then stops waiting
        for their answers at once, while a stopped one (a debugger, SIGSTOP) only pauses the run."""
        from std_msgs.msg import String

        for p in self.processes:
            if not p.announced and p.process.poll() is not None:
                p.announced = True
                self.runner.exit_pub.publish(String(data=json.dumps(
                    {"run_id": self.run_id, "node": p.spec.name, "code": p.process.returncode})))

    def wait(self, predicate, timeout: float, what, processes: list[NodeProcess]) -> None:
        """Serve the ROS side until predicate(); a RunError after timeout s or when one of processes fails.
        what: the thing waited for (or a callable giving it), for the error."""
        deadline = time.monotonic() + timeout
        while not predicate():
            self.check_alive(processes)
            self.announce_exits()
            if time.monotonic() > deadline:
                raise RunError(f"timed out after {timeout:.0f} s waiting for {what() if callable(what) else what}")
            self.runner.spin(0.05)
