"""quartercar metrics RUN.mcap: the run's metrics from the file alone."""
from __future__ import annotations

import json

from quartercar_analysis.recording_metrics import load_run, metrics_of
from quartercar_cli.api.tables import fmt


def add_arguments(parser) -> None:
    parser.add_argument("recording", help="an MCAP file written by quartercar simulate or the recorder")
    parser.add_argument("--json", action="store_true")


def run(args) -> int:
    data = load_run(args.recording)
    metrics = metrics_of(data)
    for warning in data.warnings:
        print(f"quartercar: warning: {warning}", file=__import__("sys").stderr)
    if args.json:
        print(json.dumps(metrics, indent=2))
    else:
        for key, value in metrics.items():
            print(f"  {key:28s} {fmt(value, 6)}")
    return 0
