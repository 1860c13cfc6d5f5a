"""quartercar frequency: road transmissibility through the nodes, per controller, against the linear model."""
from __future__ import annotations

import json
import sys

from quartercar_scenario.frequency import EXCITATIONS, FrequencyOptions, measure, summary_rows, write_outputs
from quartercar_scenario.runner import Runner
from quartercar_scenario.scenario import controller_names, parse_sets
from quartercar_scenario.tables import text_table
from road_profile.chirp import CHIRP_METHODS

SUMMARY_COLUMNS = ["controller", "status", "tones", "body_peak", "body_peak_hz", "body_max_error_pct",
                   "suspension_travel_max_error_pct", "tire_force_peak", "tire_force_peak_hz",
                   "tire_force_max_error_pct"]
SUMMARY_HEADERS = ["controller", "status", "points", "|X1/X3| peak", "at Hz", "X1 err %", "travel err %",
                   "|Ft/X3| peak N/m", "at Hz", "Ft err %"]


def add_arguments(parser) -> None:
    defaults = FrequencyOptions.__dataclass_fields__
    parser.add_argument("--controller", action="append", choices=controller_names(), default=[],
                        help="controller preset to measure (repeatable; default: every preset)")
    parser.add_argument("--excitation", choices=EXCITATIONS, default="multisine",
                        help="road: multisine (exact per-tone estimate, default) or chirp (H1 estimate)")
    parser.add_argument("--amplitude", type=float, default=defaults["amplitude"].default, help="road peak in m")
    parser.add_argument("--min-frequency", type=float, default=defaults["min_frequency"].default, help="Hz")
    parser.add_argument("--max-frequency", type=float, default=defaults["max_frequency"].default, help="Hz")
    parser.add_argument("--period", type=float, default=defaults["period"].default,
                        help="multisine period in s: tones are its harmonics (default: 4)")
    parser.add_argument("--periods", type=int, default=1, help="multisine: whole periods analysed (default: 1)")
    parser.add_argument("--tones", type=int, default=defaults["tones"].default,
                        help="multisine: log-spaced tones (default: 30)")
    parser.add_argument("--settle", type=float,
                        help="s simulated before the analysed window (default: until the slowest closed-loop "
                             "mode has decayed to 1e-4)")
    parser.add_argument("--chirp-duration", type=float, default=defaults["chirp_duration"].default, help="s")
    parser.add_argument("--chirp-method", choices=CHIRP_METHODS, default=defaults["chirp_method"].default)
    parser.add_argument("--segment", type=float,
                        help="chirp: Welch segments of this many s, with coherence (default: the whole record)")
    parser.add_argument("--time-step", type=float, default=1e-3, help="plant time step in s (default: 0.001)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="plant or controller parameter for every run, e.g. unsprung_mass=90")
    parser.add_argument("--runs-dir", default="runs/frequency", help="recordings (default: runs/frequency)")
    parser.add_argument("--output-dir", default="report/frequency",
                        help="csv, json and png (default: report/frequency)")
    parser.add_argument("--json", action="store_true", help="print the per-controller summary as JSON")


def options_from(args) -> FrequencyOptions:
    return FrequencyOptions(controllers=tuple(args.controller), excitation=args.excitation, amplitude=args.amplitude,
                            period=args.period, periods=args.periods, min_frequency=args.min_frequency,
                            max_frequency=args.max_frequency, tones=args.tones, settle=args.settle,
                            chirp_duration=args.chirp_duration, chirp_method=args.chirp_method,
                            segment=args.segment, time_step=args.time_step, sets=parse_sets(args.set))


def run(args) -> int:
    options = options_from(args)
    log = (lambda *_: None) if args.json else print
    runner = Runner(log=log)
    try:
        results = measure(runner, options, args.runs_dir, log=log)
    finally:
        runner.close()
    paths = write_outputs(results, options, args.output_dir)
    summary = summary_rows(results)
    if args.json:
        print(json.dumps({"controllers": summary, "outputs": paths}, indent=2))
    else:
        print(text_table(summary, SUMMARY_COLUMNS, SUMMARY_HEADERS))
        print("errors: largest |measured - model| / |model| over the points, in %")
        for kind, path in paths.items():
            print(f"{kind}: {path}")
    failed = [r for r in results if r.status != "finished"]
    for r in failed:
        print(f"quartercar: error: {r.controller}: {r.status}: {r.message}", file=sys.stderr)
    return 3 if failed else 0
