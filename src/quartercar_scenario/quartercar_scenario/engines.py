"""The engines that run a Scenario, behind one small protocol, and the one dispatch every front end uses
(`quartercar simulate`, `quartercar.simulate`).

An engine takes a validated Scenario and RunOptions, checks the options it is given before any process
starts (check(): a ScenarioError naming the setting), runs the scenario into an MCAP file and gives back a
RunResult, the same type for every engine. The names mean the same everywhere:

- "offline": the plant's step sequence with no ROS at all, in this process (offline_recording.py).
- "batched": the offline engine for many designs of one scenario, stepped together (batched.py, run_batch).
- "inprocess": every node composed in this process (InProcessRunner, inprocess.py): rclpy and the domain
  are set up once per process, the fast path of studies, sweeps and notebooks.
- "composed": every node in one container process (quartercar_scenario.container), started and stopped
  by a Runner like any node (runner.py): the realtime scheduling, the live view and Ctrl-C handling apply.
- "processes": every node in its own process, as users `ros2 run` them (runner.py).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from quartercar_scenario.run_result import RunResult
from quartercar_scenario.scenario import Scenario, ScenarioError


class OptionError(ScenarioError):
    """A run option the engine cannot honour; the message starts with the option's name (its `setting`)."""


@dataclass(frozen=True)
class RunOptions:
    """How to run a scenario, besides the scenario itself; each engine checks the ones it is given."""
    rt_priority: int | None = None  # realtime: the nodes' SCHED_FIFO priority, None 60 where permitted, 0 normal
    pin_cpus: bool = False          # each node process on the CPUs cpu_layout gives it
    foxglove: object = None         # a bridge_core.BridgeOptions: serve the run live to Foxglove
    verbose: bool = False           # the nodes' info lines on stderr too (inprocess; processes log to files)
    log: Callable[[str], None] = lambda _line: None  # the engine's own lines (domain, scheduling)
    log_dir: str | None = None      # the nodes' logs; None: beside the recording, RUN.logs/
    extra_metadata: dict | None = None  # more MCAP metadata records, {name: {key: value}}


class Engine(Protocol):
    name: str

    def check(self, scenario: Scenario, options: RunOptions) -> None:
        """Refuse, with a ScenarioError naming the setting, what this engine cannot run; before any process."""

    def run(self, scenario: Scenario, output: str, options: RunOptions) -> RunResult:
        """Run a checked scenario, recorded to output."""


def _refuse(options: RunOptions, names: tuple[str, ...], why: str) -> None:
    for name in names:
        if getattr(options, name) not in (None, False):
            raise OptionError(f"{name}: {why}", name)


def _check_rt_priority(scenario: Scenario, options: RunOptions) -> None:
    if options.rt_priority is None:
        return
    if not 0 <= options.rt_priority <= 99:
        raise OptionError(f"rt_priority must be 0..99, got {options.rt_priority}", "rt_priority")
    if scenario.mode != "realtime":
        raise OptionError("rt_priority sets the scheduling of a realtime run (mode realtime); lockstep runs at "
                          "normal priority", "rt_priority")


def _refuse_kill(scenario: Scenario, engine: str) -> None:
    if scenario.kill_controller_at is not None:
        raise ScenarioError(f"kill_controller_at needs the nodes in separate processes (engine processes, not "
                            f"{engine})", "kill_controller_at")


def _refuse_command(scenario: Scenario, engine: str) -> None:
    # Composed nodes pass the loop's topics among themselves in their process: a user's node outside it would
    # see none of them, and they none of its forces.
    if scenario.controller_command:
        raise ScenarioError(f"controller_command runs in a process of its own beside the others: engine processes, "
                            f"not {engine}", "controller_command")


class OfflineEngine:
    name = "offline"

    def check(self, scenario: Scenario, options: RunOptions) -> None:
        from quartercar_scenario.offline import check_offline

        check_offline(scenario)
        _refuse(options, ("rt_priority", "pin_cpus", "foxglove"), "the offline engine runs lockstep with no processes")

    def run(self, scenario: Scenario, output: str, options: RunOptions) -> RunResult:
        from quartercar_scenario.offline_recording import record_scenario_offline

        return record_scenario_offline(scenario, output, options.extra_metadata)


class BatchedEngine(OfflineEngine):
    """The offline engine for many designs at once (batched.py): run_batch steps them together. One scenario
    run into a recording is the offline engine's run."""

    name = "batched"

    def run_batch(self, scenario: Scenario, designs: list[dict], trajectories: bool = False,
                  on_design: Callable = lambda _result: None) -> list:
        """Each design's batched.DesignResult (its settings over the scenario's, its metrics, its Run if asked)."""
        from quartercar_scenario.batched import Batch

        self.check(scenario, RunOptions())
        return Batch(scenario, designs).run(trajectories, on_design)


class InProcessEngine:
    name = "inprocess"

    def check(self, scenario: Scenario, options: RunOptions) -> None:
        _refuse_kill(scenario, self.name)
        _refuse_command(scenario, self.name)
        _refuse(options, ("rt_priority", "pin_cpus", "foxglove"), "the inprocess engine runs every node in this "
                "process, at its scheduling, with no other process (engine composed or processes)")

    def run(self, scenario: Scenario, output: str, options: RunOptions) -> RunResult:
        from quartercar_scenario.inprocess import InProcessRunner

        runner = InProcessRunner(log=options.log, node_log_level="info" if options.verbose else "warn")
        try:
            return runner.run(scenario, output, options.log_dir, options.extra_metadata)
        finally:
            runner.close()


class ProcessesEngine:
    name = "processes"
    composed = False

    def check(self, scenario: Scenario, options: RunOptions) -> None:
        _check_rt_priority(scenario, options)
        if options.pin_cpus:
            from quartercar_scenario.cpu_layout import available_cpus, cpu_layout

            names = [spec.name for spec in (scenario.recorder(""), *scenario.nodes())]
            try:
                cpu_layout(names, available_cpus())
            except ValueError as error:
                raise OptionError(f"pin_cpus: {error}", "pin_cpus") from None

    def run(self, scenario: Scenario, output: str, options: RunOptions) -> RunResult:
        from quartercar_scenario.runner import Runner

        runner = Runner(log=options.log, rt_priority=options.rt_priority, composed=self.composed,
                        pin_cpus=options.pin_cpus, foxglove=options.foxglove)
        try:
            return runner.run(scenario, output, options.log_dir, options.extra_metadata)
        finally:
            runner.close()


class ComposedEngine(ProcessesEngine):
    name = "composed"
    composed = True

    def check(self, scenario: Scenario, options: RunOptions) -> None:
        _refuse_kill(scenario, self.name)
        _refuse_command(scenario, self.name)
        if options.pin_cpus:
            raise OptionError("pin_cpus places separate node processes; a composed run is one process", "pin_cpus")
        super().check(scenario, options)


ENGINES: dict[str, Engine] = {engine.name: engine for engine in (OfflineEngine(), BatchedEngine(), InProcessEngine(),
                                                                  ComposedEngine(), ProcessesEngine())}


def engine_named(name: str) -> Engine:
    try:
        return ENGINES[name]
    except KeyError:
        raise OptionError(f"engine must be one of {', '.join(ENGINES)}, got {name!r}", "engine") from None


def checked(scenario: Scenario, engine: str, options: RunOptions) -> Engine:
    """The one dispatch, first half: the engine named `engine`, once it has checked the scenario and options
    (a ScenarioError naming the setting otherwise). Front ends call it before they reserve an output or start
    anything, then run() the engine it gives."""
    chosen = engine_named(engine)
    chosen.check(scenario, options)
    return chosen


def run(scenario: Scenario, engine: str, output: str, options: RunOptions | None = None) -> RunResult:
    """The engine named `engine` checks the options, then runs the scenario into output."""
    options = options or RunOptions()
    return checked(scenario, engine, options).run(scenario, output, options)
