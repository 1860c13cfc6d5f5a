"""quartercar optimize: a Pareto front of a scenario's settings on the batched engine (quartercar_scenario.optimize)."""
from __future__ import annotations

import os
import sys
import time

from tqdm import tqdm

from quartercar_scenario.optimize import (
    Search,
    dask_evaluator,
    local_evaluator,
    parse_constraint,
    parse_vary,
    run_search,
    write_outputs,
)
from quartercar_scenario.scenario import Scenario, controller_names, parse_sets, road_names
from quartercar_scenario.sweep import dask_client
from quartercar_scenario.tables import text_table

SHOWN = 25  # front rows printed, spread along it


def add_arguments(parser) -> None:
    parser.add_argument("--profile", default="step", choices=road_names(), help="road profile (default: step)")
    parser.add_argument("--controller", choices=controller_names(), default="passive",
                        help="controller (default: passive)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="a setting every design shares (repeatable), as simulate's")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds per design (default: 10)")
    parser.add_argument("--time-step", type=float, default=1e-3, help="plant time step in s (default: 0.001)")
    parser.add_argument("--vary", action="append", default=[], metavar="NAME=LO:HI", required=True,
                        help="a setting to search between LO and HI (repeatable), e.g. suspension_stiffness=1e4:4e4")
    parser.add_argument("--objective", action="append", default=[], metavar="METRIC", required=True,
                        help="a metric to minimize (repeatable), e.g. weighted_rms_body_accel_mps2")
    parser.add_argument("--constraint", action="append", default=[], metavar="METRIC<=VALUE",
                        help="a bound every front design meets (repeatable), e.g. 'max_suspension_travel_m<=0.08'")
    parser.add_argument("--designs", type=int, default=1000, help="designs to evaluate in all (default: 1000)")
    parser.add_argument("--population", type=int, default=None,
                        help="designs per generation (default: an eighth of --designs, at least 10)")
    parser.add_argument("--seed", type=int, default=0, help="the search's random seed (default: 0)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=1,
                       help="local worker processes, each given whole batches (default: 1, in this process)")
    where.add_argument("--scheduler", metavar="tls://HOST:8786",
                       help="evaluate on an existing Dask cluster instead (its workers need the sourced workspace)")
    parser.add_argument("--tls-ca-file", metavar="PEM", help="with a tls:// --scheduler: its CA")
    parser.add_argument("--tls-cert", metavar="PEM", help="with a tls:// --scheduler: this client's certificate")
    parser.add_argument("--tls-key", metavar="PEM", help="with a tls:// --scheduler: this client's private key")
    parser.add_argument("--output-dir", help="where the tables and the plot go (default: report/optimize/<label>)")


def run(args) -> int:
    scenario = Scenario(profile=args.profile, controller=args.controller, duration=args.duration,
                        time_step=args.time_step, sets=parse_sets(args.set))
    search = Search(scenario, [parse_vary(text, scenario) for text in args.vary], list(args.objective),
                    [parse_constraint(text) for text in args.constraint])
    tls_files = (args.tls_ca_file, args.tls_cert, args.tls_key)
    if any(tls_files) and not (all(tls_files) and args.scheduler and args.scheduler.startswith("tls://")):
        raise ValueError("--tls-ca-file, --tls-cert and --tls-key go together, with a tls:// --scheduler")
    if args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    tls = dict(zip(("ca_file", "cert", "key"), tls_files)) if all(tls_files) else None
    directory = args.output_dir or os.path.join("report", "optimize", scenario.label)
    started = time.monotonic()
    with tqdm(total=args.designs, desc="optimize", unit="design") as bar:
        if args.scheduler or args.workers > 1:
            with dask_client(args.workers, args.scheduler, tls) as client:
                workers = len(client.scheduler_info()["workers"])
                if not workers:
                    raise RuntimeError(f"the Dask scheduler {args.scheduler} has no workers")
                outcome = run_search(search, args.designs, dask_evaluator(client, scenario, workers), args.seed,
                                     args.population, bar.update)
        else:
            outcome = run_search(search, args.designs, local_evaluator(scenario), args.seed, args.population,
                                 bar.update)
    paths = write_outputs(outcome, directory)
    shown = ["design", *(v.name for v in search.variables), *search.objectives,
             *(c.metric for c in search.constraints if c.metric not in search.objectives)]
    print(text_table([outcome.baseline, *outcome.front_rows(SHOWN)], shown))
    spread = f", {SHOWN} of them shown (all in pareto.csv)" if len(outcome.front) > SHOWN else ""
    print(f"\nPareto front: {len(outcome.front)} of {len(outcome.rows)} designs{spread} ({outcome.generations} "
          f"generations) in {time.monotonic() - started:.1f} s; the first row is the baseline (the scenario as given)")
    print(f"tables: {', '.join(paths[:3])}\nplot: {paths[3]}")
    if not outcome.front:
        print("quartercar: error: no design meets every constraint", file=sys.stderr)
        return 1
    return 0
