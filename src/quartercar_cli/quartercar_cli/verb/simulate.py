"""quartercar simulate: one scenario on an engine (quartercar_scenario.engines); prints its metrics."""
from __future__ import annotations

import dataclasses
import importlib
import json
import os
import shlex
import sys
import threading

from quartercar_common.node_support import StartupError, check_params_file
from quartercar_foxglove.bridge_core import add_bridge_arguments, bridge_options, connect_line
from quartercar_scenario import engines
from quartercar_scenario.engines import RunOptions
from quartercar_scenario.run_result import RunInterrupted, recording_state
from quartercar_scenario.scenario import (
    USER_CONTROLLER,
    Scenario,
    ScenarioError,
    controller_names,
    default_output,
    parse_sets,
)
from quartercar_scenario.scenario_file import load_scenario
from quartercar_scenario.tables import fmt, metric_lines, summary_lines
from road_profile.roads import road_names

DEFAULT_ENGINE = "processes"
ENGINES = (DEFAULT_ENGINE, *(name for name in engines.ENGINES if name != DEFAULT_ENGINE))  # the default first
# The flag of each Scenario setting and run option: the library's errors name settings, this verb its flags.
FLAGS = {"profile": "--profile", "controller": "--controller", "controller_command": "--controller-command",
         "mode": "--mode", "duration": "--duration", "time_step": "--time-step", "sets": "--set",
         "params_files": "--params", "road_from": "--road-from", "swaps": "--swap",
         "kill_controller_at": "--kill-controller-at", "right_road": "--right-road", "rt_priority": "--rt-priority",
         "pin_cpus": "--pin-cpus", "foxglove": "--foxglove", "engine": "--engine"}
LATE_WARNING_PCT = 0.1  # a realtime run with more late steps than this warns


def add_arguments(parser) -> None:
    parser.add_argument("--scenario", metavar="FILE.yaml",
                        help="read the scenario (profile, controller, duration, set, swaps, ...) from a YAML file")
    parser.add_argument("--profile", default="step", choices=road_names(), help="road profile (default: step)")
    parser.add_argument("--controller", choices=controller_names(),
                        help="controller: passive, p/pi/pid with the report's gains, skyhook, groundhook, hybrid, lqr "
                             "(default: pid)")
    parser.add_argument("--controller-command", metavar="CMD",
                        help="run CMD (any executable, split like a shell line) as the controller node: it gets "
                             "'--ros-args -r __node:=user_controller -p use_sim_time:=...', the run's domain and "
                             "/clock, and answers /plant/joint_states on /actuator/force (std_msgs/Float64)")
    parser.add_argument("--params", action="append", default=[], metavar="FILE",
                        help="ROS params YAML passed to every node (repeatable)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="set a parameter on whichever node declares it (repeatable); "
                             "model=half|full runs a half or full car with one controller per corner")
    parser.add_argument("--right-road", action="append", default=[], metavar="NAME=VALUE",
                        help="full car: a road setting of the right track that differs from the left, "
                             "e.g. amplitude=0 for a bump under the left wheels only (repeatable)")
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated seconds (default: 10, or the --road-from recording's length)")
    parser.add_argument("--time-step", type=float, default=1e-3, help="plant time step in s (default: 0.001)")
    parser.add_argument("--mode", default="lockstep", choices=("lockstep", "realtime"))
    parser.add_argument("--road-from", metavar="RUN.mcap", default="",
                        help="replay the road of an earlier recording (A/B comparisons on the same input)")
    parser.add_argument("--swap", action="append", default=[], metavar="TIME:CONTROLLER",
                        help="switch the active controller at a sim time, e.g. 2.5:passive (repeatable)")
    parser.add_argument("--kill-controller-at", type=float, metavar="T",
                        help="SIGKILL the active controller at sim time T (the plant falls back to 0 N)")
    parser.add_argument("--rt-priority", type=int, metavar="0-99",
                        help="realtime: the nodes' SCHED_FIFO priority (default 60 where the user may have "
                             "SCHED_FIFO, else normal scheduling); 0: normal scheduling")
    parser.add_argument("--pin-cpus", action="store_true",
                        help="pin each node process to CPUs: the plant shares its core with the recorder only, the "
                             "controllers and roads take the others")
    parser.add_argument("--engine", choices=ENGINES, default=None,
                        help="processes: every node its own process (default, the ROS 2 system as users ros2 run "
                             "it); composed: every node in one container process; inprocess: every node in this "
                             "process; offline: the same engine with no ROS (quarter car, one controller, a "
                             "generated road), still recorded to --output")
    parser.add_argument("--composed", action="store_true",
                        help="--engine composed: all nodes in one process and executor, loop topics in-process "
                             "(fastest lockstep)")
    parser.add_argument("--output", help="MCAP file to write (default: runs/<time>-<profile>-<controller>.mcap, "
                                         "-2, -3... for runs started in the same second)")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing --output file")
    parser.add_argument("--allow-loss", action="store_true",
                        help="exit 0 even if the recording lacks messages (realtime beside a stalled recorder)")
    parser.add_argument("--allow-degraded", action="store_true",
                        help="exit 0 even if the controller fell back to 0 N, or the road was held, for longer than "
                             "the plant's max_fallback_pct / max_road_stale_pct of the run (the status says "
                             "degraded)")
    parser.add_argument("--json", action="store_true", help="print the metrics as JSON (every metric)")
    parser.add_argument("--all", action="store_true", help="print every metric (default: the headline figures and "
                                                           "any unhealthy one)")
    add_bridge_arguments(parser, "the run")


# Options a --scenario file sets, with their defaults here: giving both is ambiguous.
SCENARIO_FLAGS = {"profile": "step", "controller": None, "controller_command": None, "mode": "lockstep",
                  "duration": None, "time_step": 1e-3,
                  "set": [], "params": [], "road_from": "", "swap": []}


def scenario_from(args) -> Scenario:
    if args.scenario:
        given = [f"--{k.replace('_', '-')}" for k, default in SCENARIO_FLAGS.items() if getattr(args, k) != default]
        if given:
            raise ScenarioError(f"--scenario {args.scenario} sets the scenario; drop {', '.join(given)}")
        scenario = load_scenario(args.scenario)
        return dataclasses.replace(scenario, kill_controller_at=args.kill_controller_at)  # validated again
    for path in args.params:
        try:
            check_params_file(path)
        except StartupError as error:
            raise ScenarioError(str(error), "params_files") from None
    command = shlex.split(args.controller_command) if args.controller_command is not None else []
    if args.controller_command is not None and args.controller:
        raise ScenarioError(f"--controller-command runs the controller; drop --controller {args.controller}")
    controller = USER_CONTROLLER if args.controller_command is not None else args.controller or "pid"
    return Scenario(profile=args.profile, controller=controller, controller_command=command, mode=args.mode,
                    duration=args.duration,
                    time_step=args.time_step, sets=parse_sets(args.set),
                    params_files=[os.path.abspath(p) for p in args.params], road_from=args.road_from,
                    swaps=[parse_swap(item) for item in args.swap], kill_controller_at=args.kill_controller_at,
                    right_road=parse_sets(args.right_road, "--right-road"))


def parse_swap(item: str) -> tuple[float, str]:
    when, sep, preset = item.partition(":")
    try:
        return float(when), preset if sep else ""
    except ValueError:
        raise ScenarioError(f"swaps expects TIME:CONTROLLER, got {item!r}", "swaps") from None


def _preload(module: str) -> None:
    """Import module ahead of its use; a failure is reported where it is used, not from this thread."""
    try:
        importlib.import_module(module)
    except Exception:
        pass


def engine_of(args) -> str:
    if args.composed and args.engine not in (None, "composed"):
        raise ScenarioError(f"--composed is --engine composed; drop one of --composed and --engine {args.engine}")
    return args.engine or ("composed" if args.composed else DEFAULT_ENGINE)


def in_flags(error: ScenarioError) -> str:
    """A library error in this verb's words: the setting it starts with as its flag (`--set NAME` for a node
    parameter), `use FLAG` for a parameter a setting gives."""
    text, setting, name = str(error), getattr(error, "setting", ""), getattr(error, "name", "")
    prefix = name or setting
    if not prefix or setting not in FLAGS or not text.startswith(prefix):
        return text
    flag = f"{FLAGS[setting]} {name}" if name else FLAGS[setting]
    instead = getattr(error, "instead", "")
    if instead in FLAGS:
        return f"{flag}: use {FLAGS[instead]}"
    return flag + text[len(prefix):]


def run(args) -> int:
    try:
        scenario, engine, options = checked_run(args)
    except ScenarioError as error:
        raise ScenarioError(in_flags(error)) from None
    for line in [*(f"--set {line}" for line in scenario.unused_set_warnings()), *scenario.pid_warnings()]:
        print(f"quartercar: warning: {line}", file=sys.stderr)
    output = args.output or default_output(scenario)
    try:
        result = record(scenario, engine, output, args, options)
    except BaseException:
        if not args.output and os.path.isfile(output) and os.path.getsize(output) == 0:
            os.remove(output)  # the name reserved for a run that never wrote to it
        raise
    return report(scenario, result, args)


def checked_run(args):
    """(scenario, engine, options), checked by the engine before any file is reserved or process started."""
    scenario = scenario_from(args)
    if args.output and os.path.exists(args.output) and not args.overwrite:
        raise ScenarioError(f"--output {args.output} exists; choose another file or pass --overwrite")
    options = RunOptions(rt_priority=args.rt_priority, pin_cpus=args.pin_cpus, foxglove=bridge_options(args),
                         log=(lambda *_: None) if args.json else print)
    return scenario, engines.checked(scenario, engine_of(args), options), options


def report(scenario: Scenario, result, args) -> int:
    """The run's metrics on stdout, its problems on stderr; the exit code (3 failed or degraded, 4 lossy)."""
    from quartercar_analysis.recording_metrics import recording_metrics
    metrics = recording_metrics(result.output)
    degraded = result.status == "finished" and result.degraded
    metrics.update(status="degraded" if degraded else result.status, recording=result.output)
    if result.message or degraded:
        metrics["message"] = result.message or degraded
    if args.json:
        print(json.dumps(metrics, indent=2))
    else:  # the recording's line came first
        print("\n".join((metric_lines if args.all else summary_lines)(metrics, skip=("recording",))))
    if scenario.mode == "realtime":
        print_timing(metrics)
    if result.status != "finished":
        print(f"quartercar: error: {result.message}", file=sys.stderr)
        return 3
    if degraded:
        print(f"quartercar: {'warning' if args.allow_degraded else 'error'}: degraded run: {degraded}"
              f"{'' if args.allow_degraded else '; --allow-degraded accepts such a run'}", file=sys.stderr)
        if not args.allow_degraded:
            return 3
    lost = {topic: share for topic, share in metrics["recorded_fraction"].items() if share is not None and share < 1}
    if lost:
        where = ", ".join(f"{topic} {100 * share:.2f} %" for topic, share in lost.items())
        print(f"quartercar: {'warning' if args.allow_loss else 'error'}: the recording lacks messages (recorded: "
              f"{where}){'' if args.allow_loss else '; --allow-loss accepts such a run'}", file=sys.stderr)
        return 0 if args.allow_loss else 4
    return 0


def record(scenario: Scenario, engine, output: str, args, options: RunOptions):
    """The run, recorded to output: its RunResult. Ctrl-C: RunInterrupted, once the nodes have stopped (the
    recorder closes its file on SIGINT), saying what the recording holds."""
    if args.foxglove:  # on stderr beside --json, whose stdout is the metrics alone
        print(connect_line(*args.foxglove), file=sys.stderr if args.json else sys.stdout, flush=True)
    if not args.json:  # where the recording goes, before the run (also where to look if it is cut short)
        print(f"recording: {os.path.abspath(output)}", flush=True)
    if engine.name != "offline":
        # The metrics' imports (scipy.signal) load while the nodes start and discover each other, instead of
        # before the first node is started.
        threading.Thread(target=_preload, args=("quartercar_analysis.recording_metrics",), daemon=True).start()
    try:
        return engine.run(scenario, output, options)
    except KeyboardInterrupt:
        raise RunInterrupted(recording_state(os.path.abspath(output), scenario)) from None


def print_timing(metrics: dict) -> None:
    """A realtime run's timing on stderr, whatever the output format; a warning when it missed deadlines."""
    late, pct, jitter = metrics.get("late_steps"), metrics.get("late_steps_pct"), metrics.get("jitter_p99_us")
    if late is None or pct is None:
        return
    print(f"realtime: {late} of {metrics.get('steps')} steps late ({pct:.2f} %), step-start jitter p99 "
          f"{fmt(jitter, 4)} us", file=sys.stderr)
    if pct > LATE_WARNING_PCT:
        print(f"quartercar: warning: more than {LATE_WARNING_PCT} % of the steps started over one time step late: "
              "the loop did not hold its rate (docs/performance.md says what helps)", file=sys.stderr)
