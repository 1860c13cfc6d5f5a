"""quartercar study: the report's study as real node runs, with report/ written from the recordings."""
from __future__ import annotations

from tqdm import tqdm

from quartercar_scenario.runner import Runner
from quartercar_scenario.study import execute, study_runs, write_report


def add_arguments(parser) -> None:
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run (default: 10)")
    parser.add_argument("--runs-dir", default="runs/study", help="where the recordings go (default: runs/study)")
    parser.add_argument("--report-dir", default="report", help="where the report goes (default: report)")


def run(args) -> int:
    runner = Runner(log=tqdm.write)
    try:
        done = execute(runner, study_runs(args.duration), args.runs_dir,
                       progress=lambda items: tqdm(items, desc="study", unit="run"))
    finally:
        runner.close()
    print(write_report(done, args.report_dir))
    print(f"\nreport: {args.report_dir}/summary.md (tables, plots); recordings: {args.runs_dir}/")
    return 0
