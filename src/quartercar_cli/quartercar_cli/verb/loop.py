"""quartercar loop: rise/settling/overshoot, margins and bandwidth of T = CG/(1+CG).

These are what Simulink's PID Tuner shows, i.e. what the report's tables are:
the reference-tracking step of the force -> body displacement loop, not a road response.
"""
from __future__ import annotations

import json

from quartercar_common.node_support import StartupError, check_params_file
from quartercar_controller.pid import PidSettings
from quartercar_plant.model import QuarterCarParameters
from quartercar_scenario.loop import characteristics
from quartercar_scenario.scenario import PID_PRESETS, parse_sets, preset_gains
from quartercar_scenario.tables import fmt


def add_arguments(parser) -> None:
    parser.add_argument("--controller", default="pid", choices=PID_PRESETS)
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="plant or PID parameter, e.g. kp=3000 or unsprung_mass=90")
    parser.add_argument("--params", metavar="FILE", help="a pid_controller params YAML (its gains are used)")
    parser.add_argument("--json", action="store_true")


def settings_from(args) -> tuple[QuarterCarParameters, PidSettings]:
    values = {**preset_gains(args.controller)}
    if args.params:
        try:
            check_params_file(args.params)
        except StartupError as error:
            raise ValueError(str(error)) from None
        import yaml
        with open(args.params, encoding="utf-8") as stream:
            for section in yaml.safe_load(stream).values():
                values.update(section["ros__parameters"])
    values.update(parse_sets(args.set))
    plant_names, pid_names = set(QuarterCarParameters.names()), set(PidSettings.names())
    unknown = set(values) - plant_names - pid_names - {"time_step", "use_sim_time"}
    if unknown:
        raise ValueError(f"unknown parameter(s) {', '.join(sorted(unknown))}")
    plant = QuarterCarParameters(**{k: v for k, v in values.items() if k in plant_names})
    pid = PidSettings(**{k: v for k, v in values.items() if k in pid_names})
    return plant, pid


def print_characteristics(result: dict) -> None:
    """The loop figures as `quartercar loop` prints them (also used by `quartercar tune`)."""
    for key, value in result.items():
        if key != "closed_loop_poles":
            print(f"  {key:24s} {fmt(value, 4)}")
    poles = ", ".join(f"{re:.3g}{im:+.3g}j" for re, im in result["closed_loop_poles"] or [])
    print(f"  {'closed_loop_poles':24s} {poles}")


def run(args) -> int:
    plant, pid = settings_from(args)
    result = characteristics(plant, pid)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print_characteristics(result)
    return 0
