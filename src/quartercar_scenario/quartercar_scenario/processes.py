"""Node processes: their launch (PR_SET_PDEATHSIG, own process group, CPUs, nice), a realtime run's scheduling
(SCHED_FIFO, else nice and the plant's EEVDF slice; the recorder's threads one by one) and their stop.

Every child gets PR_SET_PDEATHSIG, so killing the orchestrating process (even with SIGKILL) leaves no node behind.
"""
from __future__ import annotations

import ctypes
import functools
import os
import platform
import signal
import struct
import subprocess
import time
from dataclasses import dataclass

from quartercar_scenario.executables import find_executable
from quartercar_scenario.scenario import NodeSpec

CONTAINER = "container"  # the process name of a composed run
DEFAULT_RT_PRIORITY = 60  # realtime runs' SCHED_FIFO priority where permitted (docs/topics-and-timing.md)
RECORDER_PRIORITY_BELOW = 5  # the recorder's SCHED_FIFO priority is this much lower than the loop's
PEER_NICE = 10  # realtime at normal scheduling: the nice of every node but the plant
PLANT_SLICE_S = 1e-4  # realtime at normal scheduling: the plant's requested slice (EEVDF), the shortest allowed
FOXGLOVE = "foxglove_bridge"  # the live view's node (quartercar_foxglove), a process of its own
FOXGLOVE_NICE = 10  # it takes the CPU the loop leaves: the plant never waits for it

_libc = ctypes.CDLL(None, use_errno=True)
PR_SET_PDEATHSIG = 1
_SYS_SCHED_SETATTR = {"x86_64": 314, "aarch64": 274}.get(platform.machine())


def _die_with_parent():
    _libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    os.setpgrp()  # a terminal Ctrl-C reaches this CLI only; it stops the nodes in order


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


def launch(spec: NodeSpec, log_dir: str, environ: dict, command: list[str] | None = None,
           cpus: frozenset[int] | None = None, nice: int = 0) -> NodeProcess:
    """A node process as `ros2 run` starts it (or `command`), its output in LOG_DIR/NAME.log."""
    command = command or [*(spec.command or [find_executable(spec.package, spec.executable)]), *spec.ros_args()]
    log_path = os.path.join(log_dir, f"{spec.name}.log")
    with open(log_path, "w", encoding="utf-8") as stream:
        process = subprocess.Popen(command, env=environ, stdout=stream, stderr=subprocess.STDOUT,
                                   stdin=subprocess.DEVNULL, preexec_fn=functools.partial(_child_setup, cpus, nice))
    return NodeProcess(spec, process, log_path)


def stop(processes: list[NodeProcess], timeout: float = 10.0, each_at_least: float = 5.0) -> None:
    """SIGINT each one still running, then wait; SIGKILL those that have not exited within timeout, each given at
    least each_at_least s of its own (the recorder, waited last, closes its file: a slow exit of the others on a
    loaded machine must not leave it no time)."""
    for p in processes:
        if p.process.poll() is None:
            p.process.send_signal(signal.SIGINT)
    deadline = time.monotonic() + timeout
    for p in processes:
        try:
            p.process.wait(max(each_at_least, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.process.kill()
            p.process.wait()


class Scheduling:
    """One realtime run's scheduling, set on each process as it starts (its threads, DDS's too, inherit it).

    SCHED_FIFO for the loop's nodes and the recorder a little lower, still above normal tasks (left at
    normal priority it starves and drops messages). Where the user may not have SCHED_FIFO, or asks for
    normal scheduling, every node but the plant runs at nice PEER_NICE: nobody waits on those within a
    step, and the plant then wins the CPU when its deadline comes; the plant also asks for the shortest
    EEVDF slice (_request_slice). Measured in docs/performance.md ("Realtime")."""

    def __init__(self, fifo_priority: int, refused=lambda: None):
        """fifo_priority 0: normal scheduling; refused(): called when SCHED_FIFO is not permitted."""
        self.fifo_priority = fifo_priority
        self._refused = refused
        self.plant_slice = False  # the kernel took the plant's short slice
        self.name = f"SCHED_FIFO {fifo_priority}" if fifo_priority else "SCHED_OTHER"  # what the nodes got

    def schedule(self, process: subprocess.Popen, spec: NodeSpec) -> None:
        if self.fifo_priority:
            priority = self.fifo_priority - (RECORDER_PRIORITY_BELOW if spec.name == "recorder" else 0)
            try:
                os.sched_setscheduler(process.pid, os.SCHED_FIFO, os.sched_param(max(1, priority)))
                return
            except PermissionError:
                self.fifo_priority = 0
                self.name = "SCHED_OTHER"
                self._refused()
        if spec.name in ("plant", CONTAINER):
            self.plant_slice = _request_slice(process.pid, PLANT_SLICE_S)
        elif spec.name != "recorder":  # niced thread by thread once ready (schedule_recorder_threads)
            os.setpriority(os.PRIO_PROCESS, process.pid, PEER_NICE)

    def schedule_recorder_threads(self, recorder: NodeProcess) -> None:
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
                if self.fifo_priority and receive:
                    os.sched_setscheduler(int(tid), os.SCHED_FIFO, os.sched_param(self.fifo_priority))
                elif not self.fifo_priority and not receive:
                    os.setpriority(os.PRIO_PROCESS, int(tid), PEER_NICE)
            except (OSError, ValueError):  # the thread ended meanwhile
                continue

    def line(self, composed: bool) -> str:
        """What the run's nodes got, for its start-up line."""
        if composed:
            return self.name
        if self.fifo_priority:
            return f"{self.name}, the recorder {max(1, self.fifo_priority - RECORDER_PRIORITY_BELOW)}"
        plant = f", the plant on a {PLANT_SLICE_S * 1e3:g} ms slice" if self.plant_slice else ""
        return f"SCHED_OTHER, every node but the plant at nice {PEER_NICE} (the recorder's receive threads 0){plant}"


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
