"""quartercar tune: PID gains for a crossover and phase margin, or a minimum ITAE / ride cost (like pidtune).

Prints the loop characteristics `quartercar loop` prints for the gains found, then what the step road run with
them shows, each labelled with what it is a figure of, and writes the gains as a pid_controller params file.
"""
from __future__ import annotations

import json
import os
import textwrap

from quartercar_scenario.loop import characteristics_lines, loop_settings
from quartercar_scenario.scenario import parse_sets
from quartercar_scenario.tables import metric_lines
from quartercar_scenario.tune import (
    FORMS,
    LOOP_FIGURES,
    OBJECTIVES,
    TuneError,
    TuneTarget,
    road_run,
    tune,
    write_params_file,
)

WIDTH = 110  # the labels' lines


def add_arguments(parser) -> None:
    parser.add_argument("--objective", choices=OBJECTIVES, default="margin",
                        help="margin: --crossover and --phase-margin (default); itae: minimum ITAE of the "
                             "reference step; ride: minimum ride-and-handling cost")
    parser.add_argument("--form", choices=FORMS, default="pid", help="which gains to tune (default: pid)")
    parser.add_argument("--crossover", type=float, metavar="RAD_S", help="gain crossover frequency in rad/s")
    parser.add_argument("--phase-margin", type=float, metavar="DEG",
                        help="phase margin in degrees (default 60); for itae and ride a lower bound")
    parser.add_argument("--horizon", type=float, default=10.0, help="itae: step-response horizon in s (default: 10)")
    parser.add_argument("--weights", default="1,1,1", metavar="A,T,F",
                        help="ride: weights of body acceleration, suspension travel, tire force (default: 1,1,1)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="plant parameter, derivative_filter, or a starting gain, e.g. unsprung_mass=90")
    parser.add_argument("--params", metavar="FILE", help="a pid_controller params YAML: starting gains and options")
    parser.add_argument("--output", help="params YAML to write (default: runs/tune-<objective>-<form>.yaml)")
    parser.add_argument("--json", action="store_true")


def parse_weights(text: str) -> tuple[float, float, float]:
    try:
        weights = tuple(float(item) for item in text.split(","))
    except ValueError:
        raise TuneError(f"--weights expects three comma-separated numbers, got {text!r}") from None
    if len(weights) != 3:
        raise TuneError(f"--weights expects three comma-separated numbers, got {text!r}")
    return weights


def run(args) -> int:
    target = TuneTarget(objective=args.objective, form=args.form, crossover=args.crossover,
                        phase_margin=args.phase_margin, horizon=args.horizon, weights=parse_weights(args.weights))
    plant, base = loop_settings("pid", args.params, parse_sets(args.set))
    result = tune(plant, target, base)
    output = args.output or os.path.join("runs", f"tune-{args.objective}-{args.form}.yaml")
    write_params_file(result, output)
    s = result.settings
    road = road_run(plant, s)
    simulate = " ".join(["quartercar simulate --controller pid --params", output,
                         *(f"--set {k}={v:g}" for k, v in road.simulate_sets.items())])
    if args.json:
        print(json.dumps({"target": target.describe(), "kp": s.kp, "ki": s.ki, "kd": s.kd,
                          "derivative_filter": s.derivative_filter, "cost": result.cost, "notes": result.notes,
                          "loop": LOOP_FIGURES, "characteristics": result.characteristics,
                          "road_run": {"description": road.description, "metrics": road.metrics,
                                       "command": simulate},
                          "params_file": output}, indent=2))
        return 0
    print(f"target: {target.describe()}")
    if result.cost is not None:
        print(f"cost: {result.cost:.6g}" + ("  (sensitivity peak max|1/(1+L)|)" if target.objective == "margin"
                                             else "  (ride: 1 = passive)" if target.objective == "ride" else ""))
    for note in result.notes:
        print(f"note: {note}")
    print(textwrap.fill(LOOP_FIGURES, WIDTH, initial_indent="loop: ", subsequent_indent="      "))
    print("\n".join(characteristics_lines(result.characteristics)))
    print(textwrap.fill(road.description, WIDTH, initial_indent="road run: ", subsequent_indent="      "))
    print("\n".join(metric_lines(road.metrics)))
    print(f"params: {output}")
    print(f"  {simulate}")
    print(f"  ros2 run quartercar_controller pid_controller --ros-args --params-file {output}")
    return 0
