"""quartercar from Python: run a scenario on any engine, open a recording.

    import quartercar
    run = quartercar.simulate(profile="step", controller="pid", duration=3.0)     # offline: no ROS, no processes
    run.metrics["overshoot_pct"], run.t, run.body                                   # the --json keys, numpy arrays
    run = quartercar.simulate(profile="sine", controller="lqr", engine="processes", output="runs/lqr.mcap")
    again = quartercar.load("runs/lqr.mcap")
    mine = quartercar.simulate(profile="step", controller_command=["python3", "my_controller.py"])  # a user's node

The engines run the same step sequence (quartercar_plant.engine) and record the same messages, through the
dispatch `quartercar simulate --engine` uses (quartercar_scenario.engines): "offline" with no ROS at all,
"inprocess" with every node in this process, "composed" with every node in one container process,
"processes" with every node in its own process, as users `ros2 run` them. A script that uses any but
"offline" is a ROS participant on a ROS domain of its own (leased, or $ROS_DOMAIN_ID).
"""
from __future__ import annotations

import numbers
import os
import shlex
import sys
import tempfile
import warnings
from collections.abc import Sequence

from quartercar_analysis.run import Run
from quartercar_common import __version__

__all__ = ["ENGINES", "Run", "__version__", "load", "simulate", "simulate_batch"]

ENGINES = ("offline", "batched", "inprocess", "composed", "processes")  # quartercar_scenario.engines.ENGINES' names


def simulate(profile: str = "step", controller: str | None = None, duration: float = 10.0, set: dict | None = None,
             engine: str | None = None, output: str | None = None, time_step: float = 1e-3,
             controller_command: Sequence[str] | str | None = None, verbose: bool = False) -> Run:
    """Run one lockstep scenario and return its Run.

    Parameters
    ----------
    profile, controller : str
        A road profile and a registered controller (`quartercar controllers`); controller None: "pid".
    duration, time_step : float
        Simulated seconds, and the plant's step in s.
    set : dict, optional
        Any parameter any node declares, by name (`--set NAME=VALUE` of `quartercar simulate`).
    engine : {"offline", "batched", "inprocess", "composed", "processes"}, optional
        How the loop runs; every engine gives the same numbers. None: "offline", or "processes" with a
        controller_command.
    output : str, optional
        Where the MCAP recording goes; None: a temporary file, removed once read (Run.recording is None). On the
        offline engine None records nothing: the run's signals and metrics come straight from the loop (the
        batched engine's path, the same numbers), and recorded_fraction is empty.
    controller_command : sequence of str, or str, optional
        A user's executable and its arguments (a str is split like a shell line), run as the controller node
        instead of a registered controller (`quartercar simulate --controller-command`); engine "processes" or
        "composed".
    verbose : bool
        Also the nodes' info lines on stderr ("inprocess"; the "composed" and "processes" nodes' go to the files
        beside the recording either way) and the engine's own lines (its ROS domain), on stderr; by default a
        clean run writes nothing to stdout or stderr.
    """
    from quartercar_scenario import engines
    from quartercar_scenario.scenario import USER_CONTROLLER, Scenario

    for name, value in (("duration", duration), ("time_step", time_step)):
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise TypeError(f"{name} must be a number of seconds, got {type(value).__name__} {value!r}")
    if set is not None and not isinstance(set, dict):
        raise TypeError(f"set must be a dict of parameter names to values, got {type(set).__name__} {set!r}")
    if isinstance(controller_command, str):
        controller_command = shlex.split(controller_command)
    if controller_command and controller is not None:
        raise ValueError(f"controller_command runs the controller; drop controller={controller!r}")
    engine = engine or ("processes" if controller_command else "offline")
    scenario = Scenario(profile=profile, controller=USER_CONTROLLER if controller_command else controller or "pid",
                        controller_command=list(controller_command or ()), duration=float(duration),
                        time_step=float(time_step), sets=dict(set or {}))
    options = engines.RunOptions(verbose=verbose, log=_stderr_line if verbose else lambda *_: None)
    chosen = engines.checked(scenario, engine, options)  # before any file or process
    for line in scenario.warnings():
        warnings.warn(line, stacklevel=2)
    if output is not None:
        return _run(scenario, chosen, os.path.abspath(output), options, keep=True)
    if chosen.name == "offline":
        return _batch(scenario, [{}], trajectories=True)[0].run
    with tempfile.TemporaryDirectory(prefix="quartercar-") as scratch:
        return _run(scenario, chosen, os.path.join(scratch, f"{scenario.label}.mcap"), options, keep=False)


def simulate_batch(designs: Sequence[dict], trajectories: bool = False, progress=None, **common) -> list:
    """Run many designs of one scenario on the batched engine (no ROS, no recording) and return one result per
    design, in their order: a DesignResult with .settings (the design), .metrics (every registered metric, as
    simulate's) and .run (its Run, only with trajectories=True).

    Parameters
    ----------
    designs : sequence of dict
        Each design's settings by --set name over the common ones: the car's parameters, the controller's gains,
        the road's seed, ...; {} is the scenario itself.
    progress : callable, optional
        Called with each DesignResult as it is done.
    **common
        simulate's profile, controller, duration, set and time_step, shared by every design.
    """
    from quartercar_scenario.batched import designs_scenario

    if isinstance(designs, dict) or not all(isinstance(d, dict) for d in designs):
        raise TypeError("designs must be a sequence of dicts of settings by name")
    return _batch(designs_scenario(common), list(designs), trajectories, progress)


def _batch(scenario, designs: list[dict], trajectories: bool, progress=None) -> list:
    from quartercar_scenario import engines

    return engines.ENGINES["batched"].run_batch(scenario, designs, trajectories, progress or (lambda _result: None))


def load(path: str) -> Run:
    """The Run of a recording (any engine's, or a plain `quartercar simulate`'s): its signals, parameters,
    events and every registered metric (quartercar_analysis.run)."""
    from quartercar_analysis.recording_metrics import load_run
    from quartercar_analysis.run import compute_metrics, run_of
    from quartercar_scenario.offline import outcome_of

    data = load_run(path)
    for line in data.warnings:  # a damaged or incomplete file loads, and says so
        warnings.warn(f"{path}: {line.removeprefix(path + ': ')}", stacklevel=2)
    run = run_of(data, os.path.abspath(path))
    outcome = outcome_of(data.events)
    run.metrics = {**compute_metrics(run), "status": outcome["status"], "recording": run.recording}
    run.metrics.update(outcome)
    return run


def _stderr_line(line: str) -> None:
    print(line, file=sys.stderr)


def _run(scenario, engine, output: str, options, keep: bool) -> Run:
    engine.run(scenario, output, options)
    run = load(output)
    if not keep:
        run.recording = None
        run.metrics["recording"] = None
    return run
