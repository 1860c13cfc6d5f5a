"""One run of a sweep: what a Dask task executes on a worker.

By default (`"engine": "inprocess"`, quartercar_scenario.engines' name) the run is composed in the worker process
itself, on the worker's
InProcessRunner: rclpy, the imports and a ROS domain of its own are set up once per worker and serve
every run it is given, as the study's pool does. With `"engine": "processes"` (`quartercar sweep
--processes`) the run is a `quartercar simulate` child in a process group of its own, on a ROS domain
leased for it alone, with every node its own process; the child dies with the worker thread that
started it (PR_SET_PDEATHSIG), and the nodes die with the child, so a killed worker leaves no node behind.
"""
from __future__ import annotations

import ctypes
import json
import os
import signal
import socket
import subprocess
import sys
import time

from quartercar_scenario.domain_lease import DomainLease
from quartercar_scenario.scenario import Scenario, format_value

_libc = ctypes.CDLL(None, use_errno=True)
PR_SET_PDEATHSIG = 1
EXIT_DIVERGED = 3  # simulate: the run ended early (diverged, road lost) and still printed its metrics


def _own_group_dying_with_parent():
    _libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    # A worker may ignore SIGINT (sweep.dask_client); simulate and its nodes stop on it, so restore it
    # (libc's signal: Python's signal module is not safe between fork and exec).
    _libc.signal(signal.SIGINT, 0)  # SIG_DFL
    os.setpgrp()


def simulate_arguments(scenario: Scenario, output: str) -> list[str]:
    """The `quartercar simulate` command line of a scenario (its --set values as simulate parses them)."""
    args = ["simulate", "--profile", scenario.profile, "--controller", scenario.controller,
            "--mode", scenario.mode, "--duration", repr(scenario.duration),
            "--time-step", repr(scenario.time_step), "--output", output, "--json"]
    for name, value in scenario.sets.items():
        args += ["--set", f"{name}={format_value(value)}"]
    return args


def run_budget_s(scenario: Scenario) -> float:
    """Wall-time limit of one run: the runner's own stepping budget plus start-up and shutdown."""
    return max(120.0, 20 * scenario.duration) + 120.0


_runner = None  # this worker's InProcessRunner, made by its first composed run


def run_task(task: dict) -> dict:
    """task: {"label", "scenario", "output", "engine" (inprocess or processes), "arguments" (simulate's),
    "timeout_s", "node_log_level" (inprocess)}. Never raises: a failed run is a row too."""
    outcome = {"label": task["label"], "host": socket.gethostname(), "worker_pid": os.getpid(),
               "domain_id": None, "status": "error", "message": "", "metrics": {}}
    if task.get("engine", "inprocess") == "inprocess":
        return _run_composed(task, outcome)
    lease = DomainLease()
    try:
        domain = lease.acquire()
    except RuntimeError as error:
        return {**outcome, "message": str(error)}
    outcome["domain_id"] = domain
    environ = {**os.environ, "ROS_DOMAIN_ID": str(domain)}
    environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    outcome["start_time"] = time.time()
    try:
        process = subprocess.Popen([sys.executable, "-m", "quartercar_cli.main", *task["arguments"]], env=environ,
                                   stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                   text=True, preexec_fn=_own_group_dying_with_parent)
        try:
            stdout, stderr = process.communicate(timeout=task["timeout_s"])
        except subprocess.TimeoutExpired:
            _stop_group(process)
            return {**outcome, "end_time": time.time(),
                    "message": f"no result within {task['timeout_s']:.0f} s; stopped"}
    finally:
        lease.release()
    outcome["end_time"] = time.time()
    lines = [line for line in stderr.splitlines() if line.strip()]
    if process.returncode in (0, EXIT_DIVERGED):
        try:
            metrics = json.loads(stdout)
        except json.JSONDecodeError:
            return {**outcome, "message": f"simulate printed no metrics: {(lines or [''])[-1]}"}
        return {**outcome, "status": metrics.pop("status", "finished"), "message": metrics.pop("message", ""),
                "metrics": metrics}
    message = (lines or [f"simulate exited with code {process.returncode}"])[-1]
    return {**outcome, "message": message.removeprefix("quartercar: error: ")}


def _stop_group(process: subprocess.Popen) -> None:
    """SIGINT first: simulate then stops its nodes in order and finalizes the recording."""
    for sig, wait_s in ((signal.SIGINT, 15.0), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(process.pid, sig)
        except ProcessLookupError:
            return
        try:
            process.wait(wait_s)
            return
        except subprocess.TimeoutExpired:
            continue


def _run_composed(task: dict, outcome: dict) -> dict:
    global _runner
    from quartercar_analysis.recording_metrics import recording_metrics
    from quartercar_scenario.inprocess import InProcessRunner
    from quartercar_scenario.run_result import RunError

    try:
        if _runner is None:
            os.environ.pop("ROS_DOMAIN_ID", None)  # a free domain per worker: runs side by side never meet
            _runner = InProcessRunner(log=lambda *_: None, node_log_level=task.get("node_log_level", "warn"))
        outcome.update(domain_id=_runner.domain_id, start_time=time.time())
        result = _runner.run(task["scenario"], task["output"])
        metrics = recording_metrics(result.output)
    except (RunError, ValueError, OSError) as error:
        return {**outcome, "end_time": time.time(), "message": str(error)}
    return {**outcome, "end_time": time.time(), "status": result.status, "message": result.message,
            "metrics": {**metrics, "recording": result.output}}
