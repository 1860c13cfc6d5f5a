"""A pool of long-lived worker processes, each running scenarios composed in-process (InProcessRunner, the
`inprocess` engine).

Each worker pays the imports, rclpy's initialisation and its domain lease once and then runs many
scenarios; the runs are independent (one domain per worker), so N workers run N scenarios at a time.
Workers are started with the `spawn` method: a fork of a process that has initialised rclpy or DDS
inherits their threads' locks in whatever state they were.
"""
from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable
from concurrent.futures import CancelledError, Future, ProcessPoolExecutor, as_completed

from quartercar_scenario.run_result import RunError, RunResult
from quartercar_scenario.scenario import Scenario

_runner = None  # the worker's InProcessRunner


def _start_worker(log_dir: str | None) -> None:
    """A worker's set-up: its nodes' log lines to its own file (not over the caller's progress bar), rclpy, a domain."""
    global _runner
    import atexit

    from quartercar_scenario.inprocess import InProcessRunner

    path = os.devnull
    if log_dir is not None:
        os.makedirs(log_dir, exist_ok=True)
        path = os.path.join(log_dir, f"worker-{os.getpid()}.log")
    log = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    os.dup2(log, 1)
    os.dup2(log, 2)
    os.close(log)

    # Each worker on a free domain of its own, even under a $ROS_DOMAIN_ID: two plants on one domain would hear
    # each other's events.
    os.environ.pop("ROS_DOMAIN_ID", None)
    _runner = InProcessRunner(log=lambda *_: None)
    atexit.register(_runner.close)


def _run(scenario: Scenario, output: str, extra_metadata: dict | None) -> RunResult:
    return _runner.run(scenario, output, extra_metadata=extra_metadata)


def default_workers() -> int:
    """One worker per CPU this process may use."""
    return max(1, len(os.sched_getaffinity(0)))


class RunPool:
    """Runs scenarios on `workers` processes; results come back in the order the jobs were given."""

    def __init__(self, workers: int | None = None, log_dir: str | None = None):
        """log_dir: where each worker writes its nodes' log (worker-PID.log); None: nowhere."""
        self.workers = workers or default_workers()
        if self.workers < 1:
            raise ValueError(f"workers must be >= 1, got {self.workers}")
        self._executor = ProcessPoolExecutor(max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"),
                                             initializer=_start_worker, initargs=(log_dir,))

    def run_all(self, jobs: list[tuple[Scenario, str]], done: Callable[[int, RunResult], None] = lambda i, r: None,
                extra_metadata: dict | None = None) -> list[RunResult]:
        """Run every (scenario, output) job; done(index, result) is called as each one finishes.

        A run that fails raises its RunError here, after the runs already under way have ended; a scenario the
        inprocess engine cannot run is refused (ScenarioError) before any is submitted."""
        from quartercar_scenario.engines import ENGINES, RunOptions

        for scenario, _ in jobs:
            ENGINES["inprocess"].check(scenario, RunOptions())
        futures: dict[Future, int] = {self._executor.submit(_run, scenario, output, extra_metadata): index
                                      for index, (scenario, output) in enumerate(jobs)}
        results: list[RunResult | None] = [None] * len(jobs)
        failure = None
        for future in as_completed(futures):
            index = futures[future]
            try:
                results[index] = future.result()
            except CancelledError:
                continue
            except RunError as error:
                failure = failure or RunError(f"{jobs[index][0].label}: {error}")
                for pending in futures:
                    pending.cancel()
                continue
            done(index, results[index])
        if failure is not None:
            raise failure
        return results

    def close(self) -> None:
        self._executor.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> RunPool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

