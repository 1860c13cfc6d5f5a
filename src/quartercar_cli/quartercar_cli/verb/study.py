"""quartercar study: the report's study as real node runs, with report/ written from the recordings."""
from __future__ import annotations

import os

from tqdm import tqdm

from quartercar_scenario.pool import RunPool, default_workers
from quartercar_scenario.runner import Runner
from quartercar_scenario.study import execute, execute_pool, study_runs, write_report


def add_arguments(parser) -> None:
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run (default: 10)")
    parser.add_argument("--runs-dir", default="runs/study", help="where the recordings go (default: runs/study)")
    parser.add_argument("--report-dir", default="report", help="where the report goes (default: report)")
    parser.add_argument("--workers", type=int, default=default_workers(), metavar="N",
                        help="composed runs on N worker processes at a time (default: one per CPU, %(default)s)")
    parser.add_argument("--processes", action="store_true",
                        help="every node of every run as its own process, one run after another (the ROS 2 system "
                             "as users ros2 run it; slower)")


def run(args) -> int:
    if args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    runs = study_runs(args.duration)
    if args.processes:
        runner = Runner(log=tqdm.write)
        try:
            done = execute(runner, runs, args.runs_dir, progress=lambda items: tqdm(items, desc="study", unit="run"))
        finally:
            runner.close()
    else:
        logs = os.path.join(args.runs_dir, "logs")
        with tqdm(total=len(runs), desc="study", unit="run") as bar, RunPool(args.workers, logs) as pool:
            done = execute_pool(pool, runs, args.runs_dir, finished=lambda _result: bar.update())
    print(write_report(done, args.report_dir))
    print(f"\nreport: {args.report_dir}/summary.html (one page: tables, plots; also summary.md); "
          f"recordings: {args.runs_dir}/")
    return 0
