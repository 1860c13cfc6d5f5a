"""Run a scenario as separate node processes, the way a user would with `ros2 run`.

Order: recorder, road and controller start first; the plant starts with
autostart off and steps only after the recorder reports a publisher on every
recorded topic, so that no message of the run is missed. Every child gets
PR_SET_PDEATHSIG, so killing this process (even with SIGKILL) leaves no node behind.
"""
from __future__ import annotations

import ctypes
import datetime
import functools
import json
import os
import platform
import signal
import struct
import subprocess
import sys
import time
import uuid
from dataclasses import dataclass, field

from quartercar_common import contract
from quartercar_common.discovery import discovery_defaults, udp_only_environment
from quartercar_plant.sensors import publishes_true_state
from quartercar_plant.stepping import corner_node_name
from quartercar_scenario.cpu_layout import available_cpus, cpu_layout, describe
from quartercar_scenario.domain_check import (
    DomainTaken,
    RunIntake,
    RunLock,
    check_before_run,
    guarded_publishers,
    own_gids,
)
from quartercar_scenario.domain_lease import DOMAINS, DomainLease, NoFreeDomain, domain_in_use  # noqa: F401
from quartercar_scenario.executables import find_executable
from quartercar_scenario.scenario import NodeSpec, Scenario

CONTAINER = "container"  # the process name of a composed run
MAX_DOMAIN_ID = 232  # the highest ROS_DOMAIN_ID whose Fast DDS ports fit in 16 bits (ROS 2's domain ID guide)
DEFAULT_RT_PRIORITY = 60  # realtime runs' SCHED_FIFO priority where permitted (docs/topics-and-timing.md)
RECORDER_PRIORITY_BELOW = 5  # the recorder's SCHED_FIFO priority is this much lower than the loop's
PEER_NICE = 10  # realtime at normal scheduling: the nice of every node but the plant
PLANT_SLICE_S = 1e-4  # realtime at normal scheduling: the plant's requested slice (EEVDF), the shortest allowed
PLANT_EXIT_S = 10.0  # after its last event and a SIGINT, a plant that has not exited is hung
WRITER_SIDE_SETTLE_S = 0.5  # after the recorder sees every publisher, for the writers to see its readers
REALTIME_QUIET_S = 2.0  # realtime, at the end: the recorder's counts unchanged this long, it has all it will get
FOXGLOVE = "foxglove_bridge"  # the live view's node (quartercar_foxglove), a process of its own
FOXGLOVE_NICE = 10  # it takes the CPU the loop leaves: the plant never waits for it


class RunError(RuntimeError):
    """The run could not complete; the message says why in one line."""


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C during a run, its nodes stopped: the message says where the recording is and how complete."""


def recording_state(path: str, scenario: Scenario) -> str:
    """One line on the recording a stopped run left: written or not, closed or not, how many of its steps."""
    if not os.path.isfile(path) or not os.path.getsize(path):
        return f"no recording was written ({path})"
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as stream:
            summary = make_reader(stream).get_summary()
    except Exception:  # cut short: the reader's errors are its own types
        summary = None
    if summary is None or summary.statistics is None:
        return f"the recording {path} was not closed (the recorder did not finish it): it may be cut short"
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()
              if c in summary.channels}
    recorded, steps = counts.get(contract.PLANT_JOINT_STATES, 0), round(scenario.duration / scenario.time_step)
    if recorded >= steps:
        return f"the recording {path} is complete ({recorded} steps)"
    return (f"the recording {path} is closed but incomplete: {recorded} of {steps} steps "
            f"({recorded * scenario.time_step:.3f} of {scenario.duration:g} s)")


_libc = ctypes.CDLL(None, use_errno=True)
PR_SET_PDEATHSIG = 1


def _die_with_parent():
    _libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    os.setpgrp()  # a terminal Ctrl-C reaches this CLI only; it stops the nodes in order


_SYS_SCHED_SETATTR = {"x86_64": 314, "aarch64": 274}.get(platform.machine())


def _request_slice(pid: int, seconds: float) -> bool:
    """Ask the kernel's EEVDF scheduler (Linux 6.12+) for a short time slice for pid's main thread at normal
    scheduling: a shorter request gets an earlier virtual deadline, so the task wins the CPU sooner when it
    wakes. Unprivileged; os has no sched_setattr, hence the syscall. False where the kernel refuses it (older
    kernels ignore the field)."""
    if _SYS_SCHED_SETATTR is None:
        return False
    # struct sched_attr (SCHED_ATTR_SIZE_VER1): size, policy SCHED_OTHER, flags, nice 0, priority 0,
    # runtime (the slice, ns), deadline, period, util_min, util_max
    attr = ctypes.create_string_buffer(
        struct.pack("<IIQiIQQQII", 56, os.SCHED_OTHER, 0, 0, 0, round(seconds * 1e9), 0, 0, 0, 0), 56)
    return _libc.syscall(_SYS_SCHED_SETATTR, pid, attr, 0) == 0


def _child_setup(cpus: frozenset[int] | None, nice: int = 0) -> None:
    _die_with_parent()
    if cpus:  # before exec: every thread the node starts (its DDS threads too) inherits it
        os.sched_setaffinity(0, cpus)
    if nice:
        os.nice(nice)


def choose_domain(environ=os.environ, exclude=()) -> tuple[int, str, DomainLease | None]:
    """$ROS_DOMAIN_ID when set, else a free domain in 1..101 (0 is everyone's default), leased.

    The lease (a file lock, see domain_lease.py) is held until released, so two runs that start
    together on this host, from any session, never take the same domain."""
    if environ.get("ROS_DOMAIN_ID", "").strip():
        text = environ["ROS_DOMAIN_ID"].strip()
        if not text.isdigit() or int(text) > MAX_DOMAIN_ID:
            raise RunError(f"ROS_DOMAIN_ID must be an integer 0..{MAX_DOMAIN_ID}, got {environ['ROS_DOMAIN_ID']!r}")
        return int(text), "from $ROS_DOMAIN_ID", None
    lease = DomainLease([d for d in DOMAINS if d not in exclude])
    try:
        return lease.acquire(), "free domain", lease
    except NoFreeDomain as error:
        raise RunError(f"{error}; set ROS_DOMAIN_ID") from None


def git_commit(path: str) -> str:
    try:
        out = subprocess.run(["git", "-C", path, "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5)
        dirty = subprocess.run(["git", "-C", path, "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return out.stdout.strip() + ("-dirty" if dirty else "") if out.returncode == 0 else "unknown"
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"


@dataclass
class NodeProcess:
    spec: NodeSpec
    process: subprocess.Popen
    log_path: str
    exited_at: float | None = None  # monotonic time its exit was first seen
    announced: bool = False  # its exit was published on contract.NODE_EXITED

    def last_error(self) -> str:
        from quartercar_recording.writer import DISK_FULL_EXIT_CODE
        output = self.spec.parameters.get("output")
        if output and (self.process.returncode == DISK_FULL_EXIT_CODE or _no_space_left(output)):
            return f"no space left on {output}"  # the recorder's log is on that disk too
        try:
            with open(self.log_path, encoding="utf-8", errors="replace") as stream:
                lines = [line.strip() for line in stream if line.strip()]
        except OSError:
            return ""
        errors = [line for line in lines if "error" in line.lower()]
        return (errors or lines or [""])[-1]


def _no_space_left(path: str, below_bytes: int = 1 << 20) -> bool:
    """The file system of path has (next to) no room left: a recorder that ended there ran out of it, whatever its
    exit code says (a SIGINT from the runner can end it before it says so)."""
    try:
        stats = os.statvfs(os.path.dirname(os.path.abspath(path)))
    except OSError:
        return False
    return stats.f_bavail * stats.f_frsize < below_bytes


@dataclass
class RunResult:
    scenario: Scenario
    output: str
    domain_id: int
    plant_summary: dict = field(default_factory=dict)
    status: str = "finished"        # finished | diverged | road_lost
    message: str = ""
    recorder_counts: dict = field(default_factory=dict)
    # Wall seconds from run() until: every node visible, the recorder sees every topic, the plant's end of run,
    # and the nodes stopped (the run's fixed cost is the first two and the last minus the third).
    phase_s: dict = field(default_factory=dict)

    @property
    def degraded(self) -> str:
        """One line when the controller's fallback or a held road exceeded the plant's bounds, else ''."""
        return self.plant_summary.get("degraded") or ""


class Runner:
    """Runs scenarios one after another on one ROS domain."""

    def __init__(self, domain_id: int | None = None, log=print, environ=None, rt_priority: int | None = None,
                 composed: bool = False, pin_cpus: bool = False, foxglove=None):
        self.composed = composed  # all nodes in one process (quartercar_scenario.container) instead of one each
        # A bridge_core.BridgeOptions: serve the run live to Foxglove, from a bridge node process beside the loop's
        # (docs/foxglove.md)
        self.foxglove = foxglove
        self.pin_cpus = pin_cpus  # each node process on the CPUs cpu_layout gives it
        self._cpus: dict[str, frozenset[int]] = {}
        self.environ = dict(os.environ if environ is None else environ)
        self._recorder_environ = self.environ  # per run: the recorder's own transport (run())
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
        self.log = log
        # Realtime runs: None is SCHED_FIFO DEFAULT_RT_PRIORITY where permitted, 0 is normal scheduling.
        self.rt_priority = rt_priority
        self._fifo_priority = 0  # of the current run's loop nodes; 0: SCHED_OTHER, the plant's peers niced
        self._fifo_refused = False  # said once per Runner
        self._realtime = False  # the current run's mode is realtime
        self._plant_slice = False  # normal scheduling: the kernel took the plant's short slice
        self.scheduling = "SCHED_OTHER"  # what the last realtime run's nodes got
        self.log(f"ROS domain {domain_id} ({how}); discovery range {self.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']}."
                 f" Join from another terminal with: export ROS_DOMAIN_ID={domain_id}")
        # Our own participant, started later by _ros(), discovers as the nodes do.
        for key in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "FASTRTPS_DEFAULT_PROFILES_FILE"):
            if key in self.environ:
                os.environ[key] = self.environ[key]
        self._node = None
        self._exit_pub = None
        self.current: list[NodeProcess] = []

    # ROS side of the orchestrator --------------------------------------------
    def _ros(self):
        if self._node is None:
            import rclpy
            from rclpy.signals import SignalHandlerOptions
            from std_msgs.msg import Empty, String

            self._owns_rclpy = not rclpy.ok()  # an InProcessRunner in this process may have initialised it
            if self._owns_rclpy:
                rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
            self._rclpy = rclpy
            self._node = rclpy.create_node("quartercar_simulate")
            self._events: list[dict] = []
            self._status: dict = {}
            warn = lambda line: self.log(f"warning: {line}")  # noqa: E731
            # Only the run's plant's events and its recorder's status count once it starts (domain_check.py).
            self._intakes = [RunIntake(self._node, contract.PLANT_EVENTS, self._on_event, warn),
                             RunIntake(self._node, "/recorder/status", self._on_status, warn)]
            self._run_id = ""
            self._output = ""  # the current run's recording: the recorder status that names it is this run's
            self._statuses: list[tuple[float, dict]] = []  # until the start: when each status came
            self._sim_time_s = 0.0
            self._Empty, self._String = Empty, String
            self._exit_pub = self._node.create_publisher(String, contract.NODE_EXITED, contract.latched_qos())
            self._own_gids = own_gids([self._exit_pub])  # the domain check's exception
        return self._node

    def _on_status(self, msg) -> None:
        status = json.loads(msg.data)
        # This run's recorder writes this run's file: a ghost of an earlier run, or another user's recorder on
        # the domain, writes another (a path without .mcap becomes a file inside it: recorder_node).
        written = str(status.get("output", ""))
        if written != self._output and not written.startswith(self._output + os.sep):
            return
        self._status.update(status)
        if self._statuses is not None:
            self._statuses.append((time.monotonic(), dict(self._status)))

    def _on_event(self, msg) -> None:
        event = json.loads(msg.data)
        if event.get("run_id") == self._run_id:  # a previous run's plant may still be saying goodbye
            self._events.append(event)

    def close(self) -> None:
        if self._node is not None:
            self._node.destroy_node()
            if self._owns_rclpy:
                self._rclpy.try_shutdown()
            self._node = None
        if self._lease is not None:
            self._lease.release()
            self._lease = None

    def _start_plant(self, start_pub) -> None:
        """The run starts: from now on only its plant's events and its recorder's status count, and its endpoints
        are left out of this Runner's next domain check (domain_check.py)."""
        for intake in self._intakes:
            intake.start()
        self._own_gids |= guarded_publishers(self._node)
        start_pub.publish(self._Empty())

    def _spin(self, seconds: float) -> None:
        self._rclpy.spin_once(self._node, timeout_sec=seconds)
        for intake in self._intakes:
            intake.take()

    def node_parameters(self, name: str, timeout: float = 30.0, request_timeout: float = 1.0,
                        check_alive=lambda: None) -> dict:
        """All parameters of a running node, asked through its parameter services.

        The recording's provenance depends on them (metrics read the road's shape from it), so a
        node that does not answer is an error, not an empty record. A request is repeated after
        request_timeout: a service's reader can match before its response writer has matched ours, and
        the answer to a request sent in between is lost (a lone 10 s wait took a 1 s run to 12 s).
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

    # processes -------------------------------------------------------------------
    def _start(self, spec: NodeSpec, log_dir: str, command: list[str] | None = None, nice: int = 0) -> NodeProcess:
        """A node process; nice > 0: an observer at that nice, left out of the realtime scheduling."""
        command = command or [*(spec.command or [find_executable(spec.package, spec.executable)]), *spec.ros_args()]
        log_path = os.path.join(log_dir, f"{spec.name}.log")
        stream = open(log_path, "w", encoding="utf-8")
        environ = self._recorder_environ if spec.name == "recorder" else self.environ
        process = subprocess.Popen(command, env=environ, stdout=stream,
                                   stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                   preexec_fn=functools.partial(_child_setup, self._cpus.get(spec.name), nice))
        stream.close()
        if self._realtime and not nice:
            self._schedule(process, spec)
        return NodeProcess(spec, process, log_path)

    def _schedule(self, process: subprocess.Popen, spec: NodeSpec) -> None:
        """A realtime run's scheduling, set as the process starts (its threads, DDS's too, inherit it).

        SCHED_FIFO for the loop's nodes and the recorder a little lower, still above normal tasks (left at
        normal priority it starves and drops messages). Where the user may not have SCHED_FIFO, or asks for
        normal scheduling, every node but the plant runs at nice PEER_NICE: nobody waits on those within a
        step, and the plant then wins the CPU when its deadline comes; the plant also asks for the shortest
        EEVDF slice (_request_slice). Measured in docs/performance.md ("Realtime")."""
        if self._fifo_priority:
            priority = self._fifo_priority - (RECORDER_PRIORITY_BELOW if spec.name == "recorder" else 0)
            try:
                os.sched_setscheduler(process.pid, os.SCHED_FIFO, os.sched_param(max(1, priority)))
                return
            except PermissionError:
                self._fifo_priority = 0
                self.scheduling = "SCHED_OTHER"
                if not self._fifo_refused:
                    self._fifo_refused = True
                    self.log("realtime: SCHED_FIFO is not permitted for this user (needs root, CAP_SYS_NICE or an "
                             "rtprio limit in /etc/security/limits.conf); running at normal priority")
        if spec.name in ("plant", CONTAINER):
            self._plant_slice = _request_slice(process.pid, PLANT_SLICE_S)
        elif spec.name != "recorder":  # niced thread by thread once ready (_schedule_recorder_threads)
            os.setpriority(os.PRIO_PROCESS, process.pid, PEER_NICE)

    def _schedule_recorder_threads(self, recorder: NodeProcess) -> None:
        """The recorder's threads, once it sees every topic (its Fast DDS receive threads, dds.shm.PORT and
        dds.udp.PORT, are all there then). They take each sample's log time as it arrives and only wake the
        recorder: no spinning. Under SCHED_FIFO they run at the loop's priority (at the recorder's they waited
        behind the loop's nodes), its other threads below; at normal scheduling they stay at nice 0 and every
        other thread goes to PEER_NICE (a thread the niced ones start inherits their nice)."""
        task_dir = f"/proc/{recorder.process.pid}/task"
        try:
            tasks = os.listdir(task_dir)
        except OSError:
            return
        for tid in tasks:
            try:
                with open(f"{task_dir}/{tid}/comm") as stream:
                    name = stream.read().strip()
                receive = name.startswith(("dds.shm.", "dds.udp.")) and name != "dds.shm.wdog"
                if self._fifo_priority and receive:
                    os.sched_setscheduler(int(tid), os.SCHED_FIFO, os.sched_param(self._fifo_priority))
                elif not self._fifo_priority and not receive:
                    os.setpriority(os.PRIO_PROCESS, int(tid), PEER_NICE)
            except (OSError, ValueError):  # the thread ended meanwhile
                continue

    def scheduling_line(self, composed: bool) -> str:
        """What the current realtime run's nodes got, for its start-up line."""
        if composed:
            return self.scheduling
        if self._fifo_priority:
            return f"{self.scheduling}, the recorder {max(1, self._fifo_priority - RECORDER_PRIORITY_BELOW)}"
        plant = f", the plant on a {PLANT_SLICE_S * 1e3:g} ms slice" if self._plant_slice else ""
        return f"SCHED_OTHER, every node but the plant at nice {PEER_NICE} (the recorder's receive threads 0){plant}"

    @staticmethod
    def _stop(processes: list[NodeProcess], timeout: float = 10.0) -> None:
        for p in processes:
            if p.process.poll() is None:
                p.process.send_signal(signal.SIGINT)
        deadline = time.monotonic() + timeout
        for p in processes:
            try:
                p.process.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.process.kill()
                p.process.wait()

    def _check_alive(self, processes: list[NodeProcess]) -> None:
        for p in processes:
            code = p.process.poll()
            if code is not None and code != 0:
                raise RunError(f"{p.spec.name} exited with code {code}: {p.last_error()}")

    def _announce_exits(self) -> None:
        """Say on NODE_EXITED which node processes of the run have exited: a lockstep plant then stops waiting
        for their answers at once, while a stopped one (a debugger, SIGSTOP) only pauses the run."""
        for p in self.current:
            if not p.announced and p.process.poll() is not None and self._exit_pub is not None:
                p.announced = True
                self._exit_pub.publish(self._String(data=json.dumps(
                    {"run_id": self._run_id, "node": p.spec.name, "code": p.process.returncode})))

    def _wait(self, predicate, timeout: float, what: str, processes: list[NodeProcess]) -> None:
        deadline = time.monotonic() + timeout
        while not predicate():
            self._check_alive(processes)
            self._announce_exits()
            if time.monotonic() > deadline:
                raise RunError(f"timed out after {timeout:.0f} s waiting for {what() if callable(what) else what}")
            self._spin(0.05)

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
            return self._run_alone(scenario, output, log_dir, extra_metadata, composed)
        finally:
            lock.release()

    def _run_alone(self, scenario: Scenario, output: str, log_dir: str | None, extra_metadata: dict | None,
                   composed: bool | None) -> RunResult:
        composed = self.composed if composed is None else composed
        started = time.monotonic()
        self._realtime = scenario.mode == "realtime"
        self._fifo_priority = 0
        if self._realtime:
            self._fifo_priority = DEFAULT_RT_PRIORITY if self.rt_priority is None else self.rt_priority
            if self._fifo_refused:
                self._fifo_priority = 0
            self.scheduling = f"SCHED_FIFO {self._fifo_priority}" if self._fifo_priority else "SCHED_OTHER"
        node = self._ros()
        self._events.clear()
        self._status.clear()
        self._statuses = []
        # Latched, so per run: a later run's plant must not see this run's start.
        start_pub = node.create_publisher(self._Empty, "/plant/start", contract.latched_qos())
        metadata_pub = node.create_publisher(self._String, "/recorder/metadata", contract.latched_qos())
        self._run_id = uuid.uuid4().hex
        output = self._output = os.path.abspath(output)
        os.makedirs(os.path.dirname(output), exist_ok=True)
        if os.path.exists(output):
            os.remove(output)
        log_dir = log_dir or os.path.splitext(output)[0] + ".logs"
        os.makedirs(log_dir, exist_ok=True)
        # The recorder receives over UDP alone: a recorder stopped for seconds then records again (discovery.py).
        self._recorder_environ = udp_only_environment(self.environ, log_dir)
        specs = scenario.nodes()
        for spec in specs:
            if spec.name == "plant":
                spec.parameters["run_id"] = self._run_id
        loop_topics = contract.loop_topic_types(scenario.corners, scenario.tracks)
        recorder = stopped_by_the_runner(scenario.recorder(output))
        processes: list[NodeProcess] = []
        self.current = processes  # the run's node processes, for callers that watch or test them
        result = RunResult(scenario, output, self.domain_id)
        if composed and scenario.kill_controller_at is not None:
            raise RunError("--kill-controller-at needs the nodes in separate processes (not --composed)")
        if composed and self.pin_cpus:
            raise RunError("--pin-cpus places separate node processes; a --composed run is one process")
        self._cpus = {}
        if self.pin_cpus:
            try:
                self._cpus = cpu_layout([s.name for s in [recorder, *specs]], available_cpus())
            except ValueError as error:
                raise RunError(f"--pin-cpus: {error}") from None
            self.log(f"CPUs: {describe(self._cpus)}")
        try:
            # A user's command runs in a process of its own, also beside a container.
            own = [s for s in [recorder, *specs] if s.command or not composed]
            if composed:
                processes.append(self._start_container([s for s in [recorder, *specs] if not s.command], log_dir))
            processes += [self._start(spec, log_dir) for spec in own]
            if self.foxglove:
                processes.append(self._start(foxglove_spec(self.foxglove, scenario.mode == "lockstep"), log_dir,
                                             nice=FOXGLOVE_NICE))
            if self._realtime:
                self.log(f"realtime: the nodes run at {self.scheduling_line(composed)}")
            # The bridge too: its server listens once its node is up, so a client can be there from the first step.
            names = [s.name for s in specs] + ([FOXGLOVE] if self.foxglove else [])
            self._wait(lambda: all(n in self._node.get_node_names() for n in names), 30,
                       lambda: f"the nodes to start ({self._nodes_missing(specs)})", processes)
            result.phase_s["nodes_visible"] = time.monotonic() - started
            provenance = self._provenance(scenario, specs, extra_metadata, processes)
            metadata_pub.publish(self._String(data=json.dumps(provenance)))
            self._wait(lambda: self._recorder_ready(provenance, loop_topics), 30,
                       lambda: f"the recorder to see every topic ({self._recorder_missing(provenance, loop_topics)})",
                       processes)
            result.phase_s["recorder_ready"] = time.monotonic() - started
            if self._realtime and not composed:
                self._schedule_recorder_threads(processes[0])
            # The recorder sees every publisher; give the publishers' side of those matches a moment too
            # (discovery is asymmetric), or a topic's first samples can miss the recording. The moment
            # counts from when the recorder first saw them all: the parameter reads since then count.
            seen_at = next((t for t, status in self._statuses
                            if not self._publishers_missing(status, provenance, loop_topics)), time.monotonic())
            self._statuses = None
            while time.monotonic() < seen_at + WRITER_SIDE_SETTLE_S:
                self._spin(min(0.05, seen_at + WRITER_SIDE_SETTLE_S - time.monotonic()))
            self._start_plant(start_pub)
            budget = max(120.0, 20 * scenario.duration)
            # Once stepping, the plant handles a dead road or controller itself (stop, hold or fall
            # back, as an event in the recording): only the plant and the recorder must stay alive.
            essential = [p for p in processes if p.spec.name in ("plant", "recorder", CONTAINER)]
            if scenario.kill_controller_at is not None:
                self._kill_active_at(scenario, processes, essential, budget)
            self._wait(lambda: self._plant_done() or self._plant_gone(processes), budget, "the plant to finish",
                       essential)
            if not self._plant_done():
                raise RunError("the plant exited without its end of run reaching simulate (see its log: "
                               f"{next(p.log_path for p in processes if p.spec.name in ('plant', CONTAINER))})")
            final = self._plant_done()
            result.phase_s["plant_done"] = time.monotonic() - started
            # The plant's run is over (a diverged plant exits non-zero on purpose).
            processes_alive = [p for p in essential if p.spec.name != "plant"]  # a container serves on
            result.status = final["event"]
            result.message = final.get("message", "")
            summary = next((e for e in reversed(self._events) if e["event"] == "finished"), None)
            if summary is None:
                self._wait(lambda: any(e["event"] == "finished" for e in self._events), 10,
                           "the plant's summary", processes_alive)
                summary = next(e for e in reversed(self._events) if e["event"] == "finished")
            result.plant_summary = summary
            steps = summary["steps"]
            answers = _answers_expected(scenario, summary)
            truths = steps if self._plant_publishes_truth(provenance) else 0
            answer_topics = [self._answer_topic(c) for c in scenario.corners]
            # Every topic the plant writes each step, not only the states: the SIGINT below ends the plant's
            # wait for its readers' acknowledgements, so what the recorder lacks then would be lost.
            clocks = steps if scenario.mode == "lockstep" else 0
            def received_all() -> bool:
                return (all(self._recorded(topic) >= steps for topic in (
                            contract.PLANT_JOINT_STATES, contract.PLANT_IMU, contract.PLANT_ROAD))
                        and self._recorded(contract.CLOCK) >= clocks
                        and self._recorded(contract.PLANT_TRUE_JOINT_STATES) >= truths
                        and all(self._recorded(topic) >= answers for topic in answer_topics)
                        and self._recorded(contract.PLANT_EVENTS) >= 2)
            # Lockstep loses nothing (the plant waits for the recorder): the count must be reached. Realtime
            # keeps its clock instead, so a stalled recorder may have lost messages: once its counts stop
            # growing the run ends, and the metrics' recorded_fraction says what is missing.
            done = received_all if scenario.mode == "lockstep" else self._quiet_or(received_all, REALTIME_QUIET_S)
            self._wait(done, 30, lambda: f"the recorder to receive every message (counts so far: "
                       f"{self._status.get('message_counts')}, {steps} steps; lost in gaps: "
                       f"{self._status.get('lost_messages')})", processes_alive)
            plant = next((p for p in processes if p.spec.name == "plant"), None)
            clean = {0, 3, 4}  # 3 diverged, 4 road lost: reported as the run's status
            if plant is not None and plant.process.poll() is None:
                # We and the recorder have its last event: end its wait for the acknowledgements (plant_node).
                # A plant already past that wait, in Python's exit, dies of the signal instead: clean too.
                plant.process.send_signal(signal.SIGINT)
                clean.add(-signal.SIGINT)
            if plant is not None:  # composed: the container is stopped with the others below
                try:
                    code = plant.process.wait(PLANT_EXIT_S)
                except subprocess.TimeoutExpired:
                    raise RunError(f"the plant did not exit within {PLANT_EXIT_S:g} s of its last event and a "
                                   f"SIGINT: {plant.last_error()}") from None
                if code not in clean:
                    raise RunError(f"plant exited with code {code}: {plant.last_error()}")
        finally:
            self._stop(list(reversed(processes)))
            node.destroy_publisher(start_pub)
            node.destroy_publisher(metadata_pub)
        recorder_proc = processes[0] if processes else None
        if recorder_proc is not None and recorder_proc.process.returncode not in (0, None):
            raise RunError(f"{recorder_proc.spec.name} exited with code {recorder_proc.process.returncode}: "
                           f"{recorder_proc.last_error()}")
        result.recorder_counts = dict(self._status.get("message_counts", {}))
        result.phase_s["stopped"] = time.monotonic() - started
        return result

    def _start_container(self, specs: list[NodeSpec], log_dir: str) -> NodeProcess:
        """One process for every node: quartercar_scenario.container with the nodes' usual arguments."""
        path = os.path.join(log_dir, "composition.json")
        with open(path, "w", encoding="utf-8") as stream:
            json.dump([{"package": s.package, "executable": s.executable, "name": s.name, "ros_args": s.ros_args()}
                       for s in specs], stream, indent=1)
        spec = NodeSpec("quartercar_scenario", "container", CONTAINER)
        return self._start(spec, log_dir, [sys.executable, "-m", "quartercar_scenario.container", path])

    def _kill_active_at(self, scenario: Scenario, processes: list[NodeProcess], essential: list[NodeProcess],
                        budget: float) -> None:
        """SIGKILL the controller active at the given sim time (watchdog tests and demos)."""
        from rosgraph_msgs.msg import Clock

        clock = {"t": -1.0}
        subscription = self._node.create_subscription(
            Clock, contract.CLOCK, lambda m: clock.update(t=m.clock.sec + m.clock.nanosec * 1e-9),
            contract.loop_qos())
        if scenario.mode == "realtime":  # no /clock: count wall time from the plant's first step instead
            self._wait(lambda: any(e["event"] == "started" for e in self._events) or self._plant_done(), budget,
                       "the plant to start", essential)
            start = time.monotonic()
            clock_now = lambda: time.monotonic() - start
        else:
            clock_now = lambda: clock["t"]
        try:
            self._wait(lambda: clock_now() >= scenario.kill_controller_at or self._plant_done(), budget,
                       f"sim time {scenario.kill_controller_at} s", essential)
        finally:
            self._node.destroy_subscription(subscription)
        victim = scenario.active_at(scenario.kill_controller_at)
        victims = {corner_node_name(victim, corner) for corner in scenario.corners}  # every corner's node
        for p in processes:
            if p.spec.name in victims:
                p.process.kill()
                self.log(f"killed {victim} (SIGKILL) at sim time {max(clock_now(), 0):.3f} s")

    def _quiet_or(self, predicate, quiet_s: float):
        """A predicate: predicate() or the recorder's counts unchanged for quiet_s."""
        seen = {"counts": None, "since": time.monotonic()}

        def check() -> bool:
            if predicate():
                return True
            counts = self._status.get("message_counts")
            if counts != seen["counts"]:
                seen.update(counts=dict(counts or {}), since=time.monotonic())
            return time.monotonic() - seen["since"] >= quiet_s
        return check

    def _answer_topic(self, corner: str) -> str:
        """Where a corner's controller answers: the stamped topic, or the plain one for a controller that
        publishes only that (a user's, on the public contract)."""
        stamped = contract.actuator_force_stamped_topic(corner)
        publishers = self._status.get("publisher_counts", {})
        return stamped if publishers.get(stamped) or not publishers.get(contract.actuator_force_topic(corner)) \
            else contract.actuator_force_topic(corner)

    def _nodes_missing(self, specs: list[NodeSpec]) -> str:
        missing = [s for s in specs if s.name not in self._node.get_node_names()]
        hints = [f"{s.name} is started as '{' '.join(s.command)} --ros-args -r __node:={s.name} ...': its "
                 "rclpy.init() must take those arguments" for s in missing if s.command]
        return "; ".join([f"not seen: {', '.join(s.name for s in missing)}", *hints])

    def _recorded(self, topic: str) -> int:
        return int(self._status.get("message_counts", {}).get(topic, 0))

    @staticmethod
    def _plant_publishes_truth(provenance: dict) -> bool:
        plant = provenance.get("quartercar.parameters.plant", {})
        return publishes_true_state({k: json.loads(v) for k, v in plant.items()})

    def _recorder_ready(self, provenance: dict, topics=contract.RECORDED_TOPICS) -> bool:
        return not self._recorder_missing(provenance, topics)

    def _recorder_missing(self, provenance: dict, topics=contract.RECORDED_TOPICS) -> str:
        """What the recorder has not seen yet ("" once ready): a publisher on every loop topic and the
        run's metadata records."""
        if not self._status:
            return "no status from the recorder on /recorder/status"
        missing = self._publishers_missing(self._status, provenance, topics)
        records = self._status.get("metadata_records", 0)
        return "; ".join([*(["no publisher seen on " + ", ".join(missing)] if missing else []),
                          *([f"{records} of {len(provenance)} metadata records"] if records < len(provenance) else [])])

    def _publishers_missing(self, status: dict, provenance: dict, topics) -> list[str]:
        """The recorded topics on which the recorder has not seen a publisher in this status."""
        publishers = status.get("publisher_counts", {})
        optional = [contract.PLANT_EVENTS]
        if not self._plant_publishes_truth(provenance):
            optional.append(contract.PLANT_TRUE_JOINT_STATES)
        if json.loads(provenance.get("quartercar.scenario", {}).get("controller_command", "[]")):
            # A user's (quarter-car) controller answers on either force topic; the plant takes the stamped one.
            pair = (contract.ACTUATOR_FORCE, contract.ACTUATOR_FORCE_STAMPED)
            optional += pair if any(publishers.get(t) for t in pair) else pair[1:]
        return [t for t in topics if t not in optional and not publishers.get(t)]

    def _plant_gone(self, processes: list[NodeProcess], grace_s: float = 5.0) -> bool:
        """The plant process ended (code 0) and its last event had grace_s to arrive."""
        plant = next((p for p in processes if p.spec.name == "plant"), None)
        if plant is None or plant.process.poll() is None:
            return False
        plant.exited_at = plant.exited_at or time.monotonic()
        return time.monotonic() - plant.exited_at > grace_s

    def _plant_done(self):
        return next((e for e in self._events if e["event"] in ("finished", "diverged", "road_lost")), None)

    def _provenance(self, scenario: Scenario, specs: list[NodeSpec], extra: dict | None,
                    processes: list[NodeProcess]) -> dict:
        check = lambda: self._check_alive(processes)
        return provenance(scenario, {spec.name: self.node_parameters(spec.name, check_alive=check) for spec in specs},
                          self.domain_id, extra)


def _answers_expected(scenario: Scenario, summary: dict) -> int:
    """The answers the recorder must hold on each answer topic: one per step, unless the active controller was
    lost for a while (killed, stopped): then as many as it sent, which nobody can count."""
    if scenario.kill_controller_at is not None or summary.get("fallback_spans"):
        return 0
    return summary["steps"]


def stopped_by_the_runner(recorder: NodeSpec) -> NodeSpec:
    """The recorder does not end with the plant's run by itself: the Runner stops it once its counts say it has
    every message."""
    recorder.parameters["stop_after_run"] = False
    return recorder


def foxglove_spec(options, use_sim_time: bool) -> NodeSpec:
    """The live view's bridge node (quartercar_foxglove bridge_node, as `ros2 run` starts it); options: a
    bridge_core.BridgeOptions."""
    return NodeSpec("quartercar_foxglove", "bridge_node", FOXGLOVE, options.parameters(use_sim_time))


def start_foxglove_bridge(options, use_sim_time: bool, extra_args: tuple[str, ...] = ()) -> subprocess.Popen:
    """The bridge node beside a process that is not a Runner (quartercar play): it dies with this process,
    its output goes where this process's goes."""
    spec = foxglove_spec(options, use_sim_time)
    return subprocess.Popen([find_executable(spec.package, spec.executable), *spec.ros_args(), *extra_args],
                            stdin=subprocess.DEVNULL, preexec_fn=functools.partial(_child_setup, None, FOXGLOVE_NICE))


def provenance(scenario: Scenario, parameters: dict[str, dict], domain_id: int, extra: dict | None = None) -> dict:
    """MCAP metadata records: enough to understand and re-run the file alone.

    parameters: every node's parameters as it reports them, by node name."""
    from quartercar_common import __version__

    root = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))
    metadata = {
        "quartercar.scenario": {k: json.dumps(v) for k, v in scenario.describe().items()},
        "quartercar.version": {"version": __version__, "git_commit": git_commit(root),
                               "python": sys.version.split()[0],
                               "start_time": datetime.datetime.now(datetime.UTC).isoformat(),
                               "ros_domain_id": str(domain_id)},
    }
    for name, values in parameters.items():
        metadata[f"quartercar.parameters.{name}"] = {k: json.dumps(v) for k, v in values.items()}
    if scenario.road_from:
        # Step metrics need the source road's shape (height, start): carry its parameters over.
        from quartercar_recording.reader import read_recording
        road_from = read_recording(scenario.road_from)
        for warning in road_from.warnings:  # the replayed road comes from a damaged or incomplete file
            print(f"quartercar: warning: --road-from {scenario.road_from}: "
                  f"{warning.removeprefix(scenario.road_from + ': ')}", file=sys.stderr)
        source = road_from.metadata.get("quartercar.parameters.road", {})
        metadata["quartercar.road_source"] = {**source, "recording": json.dumps(os.path.abspath(
            scenario.road_from))}
    for name, record in (extra or {}).items():
        metadata[name] = {k: str(v) for k, v in record.items()}
    return metadata
