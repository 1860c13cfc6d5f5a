"""quartercar sweep STUDY.yaml: a study file's runs in parallel (Dask), with a results table and plots."""
from __future__ import annotations

import os
import sys
import time

from argcomplete.completers import FilesCompleter
from tqdm import tqdm

from quartercar_scenario.pool import default_workers
from quartercar_scenario.study_file import load_study
from quartercar_scenario.sweep import (
    RESULT_STATUSES,
    dask_client,
    describe_runs,
    execute,
    find_study,
    shipped_studies,
    write_report,
)


def add_arguments(parser) -> None:
    study = parser.add_argument("study", metavar="STUDY.yaml",
                                help=f"a study file, or the name of a shipped one ({', '.join(shipped_studies())})")
    # <TAB>: the shipped studies' names and the study files here
    study.completer = lambda prefix, **_kwargs: [*shipped_studies(), *FilesCompleter(("yaml", "yml"))(prefix)]
    where = parser.add_mutually_exclusive_group()
    # A lockstep run is a ping-pong of its nodes: about one core busy, so one run per core.
    where.add_argument("--workers", type=int, default=default_workers(),
                       help="local worker processes, i.e. runs at once (default: one per CPU, %(default)s)")
    where.add_argument("--scheduler", metavar="tls://HOST:8786",
                       help="run on an existing Dask cluster instead (its workers need the sourced workspace); "
                            "tcp:// has neither authentication nor encryption")
    parser.add_argument("--tls-ca-file", metavar="PEM", help="with a tls:// --scheduler: the CA that signed its "
                                                            "certificate")
    parser.add_argument("--tls-cert", metavar="PEM", help="with a tls:// --scheduler: this client's certificate")
    parser.add_argument("--tls-key", metavar="PEM", help="with a tls:// --scheduler: this client's private key")
    parser.add_argument("--dashboard", metavar="HOST:PORT",
                        help="serve the local cluster's Dask dashboard there (no authentication; default: no HTTP "
                             "server at all)")
    parser.add_argument("--runs-dir", help="where the recordings go (default: runs/sweep/<study name>)")
    parser.add_argument("--report-dir", help="where the tables and plots go (default: report/sweep/<study name>)")
    parser.add_argument("--retries", type=int, default=0, metavar="N",
                        help="run again, up to N times, a run that gave no result (lost road, timeout; default: 0)")
    parser.add_argument("--processes", action="store_true",
                        help="every run as a simulate child with every node its own process (default: composed "
                             "in the Dask worker, which sets rclpy and a ROS domain up once)")
    parser.add_argument("--record", action="store_true",
                        help="run and record every run on the nodes (default: the runs the batched engine can take "
                             "run on it, unrecorded, with the same metrics)")
    parser.add_argument("--verbose", action="store_true",
                        help="the composed runs' node info lines too (default: their warnings and errors only)")
    parser.add_argument("--dry-run", action="store_true", help="list the runs and exit")


def run(args) -> int:
    study = load_study(find_study(args.study))
    tls_files = (args.tls_ca_file, args.tls_cert, args.tls_key)
    if any(tls_files) and not (all(tls_files) and args.scheduler and args.scheduler.startswith("tls://")):
        raise ValueError("--tls-ca-file, --tls-cert and --tls-key go together, with a tls:// --scheduler")
    if args.scheduler and not args.scheduler.startswith("tls://"):
        print(f"quartercar: warning: {args.scheduler} is not tls://: anyone who can reach it can run code "
              "on its workers, and the traffic is not encrypted", file=sys.stderr)
    tls = dict(zip(("ca_file", "cert", "key"), tls_files)) if all(tls_files) else None
    if args.dry_run:
        print(describe_runs(study))
        print(f"\n{len(study.runs())} runs of {study.duration:g} s")
        return 0
    if args.workers < 1 or args.retries < 0:
        raise ValueError(f"--workers must be >= 1 and --retries >= 0, got {args.workers} and {args.retries}")
    runs_dir = args.runs_dir or os.path.join("runs", "sweep", study.name)
    report_dir = args.report_dir or os.path.join("report", "sweep", study.name)
    started = time.monotonic()
    if args.dashboard and args.scheduler:
        raise ValueError("--dashboard is the local cluster's; an existing --scheduler serves its own")
    with dask_client(args.workers, args.scheduler, tls, dashboard=args.dashboard) as client:
        workers = len(client.scheduler_info()["workers"])
        if not workers:
            raise RuntimeError(f"the Dask scheduler {args.scheduler} has no workers; start some with "
                               f"`dask worker {args.scheduler} --nthreads 1`")
        tqdm.write(f"Dask: {args.scheduler or 'local cluster'}, {workers} worker(s), "
                   f"ready in {time.monotonic() - started:.1f} s")
        with tqdm(total=len(study.runs()), desc=study.name, unit="run") as bar:
            def on_result(row):
                bar.set_postfix_str(f"{row['run']} {row['status']}")
                bar.update()
                if row["status"] not in RESULT_STATUSES:
                    tqdm.write(f"{row['run']}: {row['status']}: {row['message']}")
            outcome = execute(study, client, runs_dir, on_result, retries=args.retries,
                              engine="processes" if args.processes else "inprocess", verbose=args.verbose,
                              batched=not (args.record or args.processes))
    report = write_report(study, outcome, report_dir)
    print(report["text"])
    print(f"\n{len(outcome.rows)} runs in {outcome.batch_wall_s:.1f} s on {outcome.workers} worker(s): "
          f"{outcome.runs_per_minute:.2f} runs/min")
    print(f"tables: {', '.join(report['tables'])}\nplots: {', '.join(report['plots'])}")
    if outcome.failed:
        first = outcome.failed[0]
        print(f"quartercar: error: {len(outcome.failed)} of {len(outcome.rows)} runs gave no result; first: "
              f"{first['run']} ({first['status']}): {first['message']}", file=sys.stderr)
        return 1
    return 0
