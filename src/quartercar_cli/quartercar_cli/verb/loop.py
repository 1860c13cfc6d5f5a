"""quartercar loop: rise/settling/overshoot, margins and bandwidth of T = CG/(1+CG).

These are what Simulink's PID Tuner shows, i.e. what the report's tables are: the reference-tracking
step of the force -> measurement loop, not a road response. The report's own loop is
`--plant-form report --set measurement=suspension_deflection` (src/quartercar_analysis/LOOP.md).
"""
from __future__ import annotations

import json

from quartercar_analysis.loop import PLANT_FORMS
from quartercar_scenario.loop import characteristics, characteristics_lines, loop_settings
from quartercar_scenario.scenario import parse_sets, pid_presets


def add_arguments(parser) -> None:
    parser.add_argument("--controller", default="pid", choices=pid_presets())
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="plant or PID parameter, e.g. kp=3000 or unsprung_mass=90")
    parser.add_argument("--plant-form", default="physical", choices=PLANT_FORMS,
                        help="physical: the force acts between the masses (the plant node's model); report: "
                             "+F on both masses, the report's eqs. 8-13")
    parser.add_argument("--params", metavar="FILE", help="a pid_controller params YAML (its gains are used)")
    parser.add_argument("--json", action="store_true")


def run(args) -> int:
    plant, pid = loop_settings(args.controller, args.params, parse_sets(args.set))
    result = characteristics(plant, pid, args.plant_form)
    print(json.dumps(result, indent=2) if args.json else "\n".join(characteristics_lines(result)))
    return 0
