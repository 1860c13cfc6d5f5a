"""quartercar compare A.mcap B.mcap ...: metrics side by side (with B - A) and overlaid plots."""
from __future__ import annotations

import json
import sys

from quartercar_analysis.compare import metric_differences, plot_overlay
from quartercar_analysis.recording_metrics import load_run
from quartercar_scenario.tables import fmt


def add_arguments(parser) -> None:
    parser.add_argument("recordings", nargs="+", metavar="RUN.mcap", help="two or more recordings")
    parser.add_argument("--plot", default="report/compare.png", help="PNG to write (default: report/compare.png)")
    parser.add_argument("--json", action="store_true")


def run(args) -> int:
    if len(args.recordings) < 2:
        raise ValueError("compare needs at least two recordings")
    runs = [load_run(path) for path in args.recordings]
    for run in runs:  # a damaged or incomplete file is compared, and said so
        for warning in run.warnings:
            print(f"quartercar: warning: {run.path}: {warning.removeprefix(run.path + ': ')}", file=sys.stderr)
    labels, table = metric_differences(runs, table_cells=not args.json)
    plot = plot_overlay(runs, args.plot)
    if args.json:
        print(json.dumps({"runs": labels, "metrics": table, "plot": plot}, indent=2))
        return 0
    headers = ["metric", *labels, *(f"{b} - {labels[0]}" for b in labels[1:])]
    rows = [[key, *(fmt(v, 5) for v in values)] for key, values in table.items()]
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(headers)]
    for line in [headers, ["-" * w for w in widths], *rows]:
        print("  ".join(cell.ljust(w) if i == 0 else cell.rjust(w) for i, (cell, w) in enumerate(zip(line, widths))))
    print(f"\nplot: {plot}")
    return 0
